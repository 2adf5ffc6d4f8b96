"""The documented layout is enough: plain msgpack + struct/numpy read and write payloads."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import msgpack
import numpy as np

from codec import (
    EMBEDDING_DIM,
    SCHEMA_VERSION,
    DecisionMsg,
    EmbeddingMsg,
    decode_decision,
    decode_embedding,
    decode_frame,
    decode_seen,
    decode_truth,
    decode_vote,
    encode,
)

WIRE_MD = Path(__file__).resolve().parents[2] / "docs" / "wire.md"


def sample_embedding() -> EmbeddingMsg:
    emb = np.sin(np.arange(EMBEDDING_DIM) * 0.1)
    return EmbeddingMsg(robot="r3", human=5, frame=77, ts=1.7e9, emb=emb, vis=0.625)


def test_plain_msgpack_and_struct_read_an_embedding() -> None:
    msg = sample_embedding()
    m = msgpack.unpackb(encode(msg), raw=False)
    assert set(m) == {"v", "robot", "human", "frame", "ts", "emb", "vis"}
    assert m["v"] == SCHEMA_VERSION and m["robot"] == "r3" and m["human"] == 5 and m["frame"] == 77
    assert isinstance(m["emb"], bytes) and len(m["emb"]) == 4 * EMBEDDING_DIM
    values = struct.unpack(f"<{EMBEDDING_DIM}f", m["emb"])
    assert np.array_equal(np.array(values, dtype=np.float32), msg.emb)
    assert m["vis"] == 0.625 and m["ts"] == 1.7e9


def test_docs_example_decodes_an_embedding() -> None:
    text = WIRE_MD.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    source = next(b for b in blocks if "def read_embedding" in b)
    namespace: dict = {}
    exec(source, namespace)
    msg = sample_embedding()
    out = namespace["read_embedding"](encode(msg))
    assert out["robot"] == "r3" and out["human"] == 5 and out["frame"] == 77
    assert np.array_equal(out["emb"], msg.emb)


def f32(*values: float) -> bytes:
    return struct.pack(f"<{len(values)}f", *values)


def test_hand_built_payloads_from_the_docs_decode() -> None:
    """An outside tool writing exactly what docs/wire.md says is accepted."""
    head = {"v": SCHEMA_VERSION, "robot": "cam7", "frame": 10, "ts": 1.7e9}
    emb = decode_embedding(msgpack.packb(
        {**head, "human": 1, "emb": np.zeros(128, "<f4").tobytes(), "vis": 1}
    ))
    assert emb.vis == 1.0
    frame = decode_frame(msgpack.packb({
        **head, "t": 1.0, "pose": f32(0, 0, 0), "cam": f32(600, 600, 320, 240, 640, 480, 0.5, 15),
        "cls": [0, 9], "box": f32(1, 2, 3, 4, 5, 6, 7, 8), "conf": f32(0.9, 0.4),
        "track": [1, -1], "color": f32(0.1, 0.2, 0.3, 0.4, 0.5, 0.6),
        "kp": [{"det": 0, "kp": f32(*([10.0, 20.0, 0.5] * 17))}], "vis": 0.3,
    }, use_bin_type=True))
    assert frame.box.tolist() == [[1, 2, 3, 4], [5, 6, 7, 8]] and frame.kp[0].shape == (17, 3)
    truth = decode_truth(msgpack.packb({
        "v": SCHEMA_VERSION, "robot": "sim", "frame": 10, "ts": 1.0,
        "humans": [{"human": 1, "pos": f32(2.5, 3.5), "label": 3, "future": [3, 3, 0]}],
        "views": [{"robot": "cam7", "det": [0], "human": [1]}],
    }, use_bin_type=True))
    assert truth.humans[0].future.tolist() == [3, 3, 0]
    assert truth.views[0].human.tolist() == [1]
    vote = decode_vote(msgpack.packb({
        **head, "human": 1, "pred": 2, "conf": 0.7, "vis": 0.3, "mode": "collective-4",
        "probs": f32(0.1, 0.1, 0.7, 0.1),
    }, use_bin_type=True))
    assert vote.n_robots == 4
    decision = decode_decision(msgpack.packb({
        **head, "human": 1, "frame_ts": 1.7e9 - 0.01, "pred": 2, "mode": "ego", "n": 1,
        "voters": ["cam7"],
        "weights": f32(0, 0, 1, 0),
    }, use_bin_type=True))
    assert isinstance(decision, DecisionMsg) and decision.voters == ("cam7",)
    seen = decode_seen(msgpack.packb({
        **head, "humans": [1, 4], "det": [0, 3], "pos": f32(1, 2, 3, 4), "vel": f32(0, 0, 0, 0),
        "std": f32(0.2, 0.4), "app": f32(0.9, 0.8, 0.1, 0.1, 0.2, 0.8), "born": [0, 7],
        "since": [3, 7],
    }, use_bin_type=True))
    assert seen.humans.tolist() == [1, 4] and seen.pos.tolist() == [[1, 2], [3, 4]]
