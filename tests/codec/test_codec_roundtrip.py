"""Explicit round trips of every message, defaults, equality and key_of."""

from __future__ import annotations

import dataclasses

import msgpack
import numpy as np
import pytest

import codec
from codec import (
    EMBEDDING_DIM,
    NUM_KEYPOINTS,
    SCHEMA_VERSION,
    CodecError,
    DecisionMsg,
    EmbeddingMsg,
    FrameMsg,
    SeenMsg,
    TruthHuman,
    TruthMsg,
    TruthView,
    VoteMsg,
    decode,
    decode_decision,
    decode_embedding,
    decode_frame,
    decode_sample,
    decode_seen,
    decode_truth,
    decode_vote,
    encode,
    key_of,
)

CAM = [600.0, 600.0, 320.0, 240.0, 640.0, 480.0, 0.45, 12.0]


def make_frame() -> FrameMsg:
    rng = np.random.default_rng(0)
    return FrameMsg(
        robot="r1", frame=120, ts=1_700_000_000.25, t=12.0, pose=[1.5, -2.0, 0.75], cam=CAM,
        cls=[0, 4, 9], box=[[10, 20, 50, 200], [100, 100, 180, 160], [300, 50, 400, 220]],
        conf=[0.95, 0.7, 0.6], track=[3, -1, -1], color=rng.random((3, 3)),
        kp={0: np.column_stack([rng.random((NUM_KEYPOINTS, 2)) * 640,
                                rng.random(NUM_KEYPOINTS)])},
        vis=0.42,
    )


def make_all() -> list[codec.Message]:
    emb = np.linspace(-1, 1, EMBEDDING_DIM)
    return [
        make_frame(),
        TruthMsg(frame=120, ts=1.0, humans=(
            TruthHuman(human=3, pos=[4.0, 5.5], label=2, future=[2, 2, 3]),
            TruthHuman(human=7, pos=[0.0, 1.0], label=0),
        ), views=(TruthView(robot="r1", det=[0], human=[3]), TruthView(robot="r2"))),
        EmbeddingMsg(robot="r2", human=3, frame=120, ts=2.0, emb=emb, vis=0.5),
        VoteMsg(robot="r2", human=3, frame=120, ts=2.0, pred=1, conf=0.8, vis=0.5,
                mode="collective-3", probs=[0.1, 0.8, 0.05, 0.05]),
        DecisionMsg(robot="r2", human=3, frame=120, ts=2.0, frame_ts=1.9, pred=1, mode="ego", n=2,
                    voters=("r1", "r2"), weights=[0.0, 1.5, 0.5, 0.0]),
        SeenMsg(robot="r2", frame=120, ts=2.0, humans=[3, 7], det=[4, 1],
                pos=[[1.5, -2.0], [7.25, 3.0]], vel=[[0.5, 0.0], [-1.0, 0.25]], std=[0.2, 0.5],
                app=[[0.9, 0.8, 0.1], [0.1, 0.2, 0.8]], born=[12, 100], since=[40, 100]),
        SeenMsg(robot="r3", frame=120, ts=2.0, humans=[]),
    ]


@pytest.mark.parametrize("msg", make_all(), ids=lambda m: m.KIND)
def test_round_trip(msg: codec.Message) -> None:
    payload = encode(msg)
    specific = {
        "frame": decode_frame, "truth": decode_truth, "embedding": decode_embedding,
        "vote": decode_vote, "decision": decode_decision, "seen": decode_seen,
    }[msg.KIND]
    assert specific(payload) == msg
    assert decode(msg.KIND, payload) == msg
    assert decode_sample(key_of(msg, "lab"), payload) == msg
    assert encode(decode(msg.KIND, payload)) == payload  # deterministic bytes
    assert msgpack.unpackb(payload)["v"] == SCHEMA_VERSION


def test_arrays_are_float32_and_int64_copies() -> None:
    src = np.arange(EMBEDDING_DIM, dtype=np.float64)
    msg = EmbeddingMsg(robot="r1", human=0, frame=0, ts=0.0, emb=src, vis=1)
    assert msg.emb.dtype == np.float32 and msg.emb.flags.c_contiguous
    src[0] = 99.0
    assert msg.emb[0] == 0.0
    assert isinstance(msg.vis, float)
    f = make_frame()
    assert f.cls.dtype == np.int64 and f.track.dtype == np.int64
    assert f.box.shape == (3, 4) and f.kp[0].shape == (NUM_KEYPOINTS, 3)
    decoded = decode_frame(encode(f))
    assert decoded.box.flags.writeable  # an owned copy, not a view on the payload


def test_frame_defaults_empty() -> None:
    msg = FrameMsg(robot="r1", frame=0, ts=0.0, t=0.0, pose=[0, 0, 0], cam=CAM)
    assert msg.num_detections == 0 and msg.box.shape == (0, 4) and msg.color.shape == (0, 3)
    back = decode_frame(encode(msg))
    assert back == msg and back.kp == {}


def test_frame_accepts_empty_lists_for_empty_columns() -> None:
    msg = FrameMsg(robot="r1", frame=0, ts=0.0, t=0.0, pose=[0, 0, 0], cam=CAM,
                   cls=[], box=[], conf=[], track=[], color=[])
    assert msg.box.shape == (0, 4)


def test_max_size_frame_fits() -> None:
    m = codec.MAX_DETECTIONS
    msg = FrameMsg(
        robot="r" * 32, frame=2**63 - 1, ts=1e9, t=1e6, pose=[0, 0, 0], cam=CAM,
        cls=[0] * 16 + [1] * (m - 16), box=np.tile([0, 0, 1, 1], (m, 1)), conf=np.ones(m),
        track=[-1] * m,
        color=np.zeros((m, 3)), kp={d: np.zeros((NUM_KEYPOINTS, 3)) for d in range(16)},
        vis=1.0,
    )
    payload = encode(msg)
    assert len(payload) < codec.MAX_PAYLOAD_BYTES
    assert decode_frame(payload) == msg


def test_max_size_seen_fits() -> None:
    k = codec.MAX_DETECTIONS
    msg = SeenMsg(robot="r" * 32, frame=2**63 - 1, ts=1e9, humans=list(range(k)),
                  det=list(range(k)), pos=np.zeros((k, 2)), vel=np.zeros((k, 2)),
                  std=np.ones(k), app=np.zeros((k, 3)), born=[2**63 - 1] * k,
                  since=[2**63 - 1] * k)
    payload = encode(msg)
    assert len(payload) < codec.MAX_PAYLOAD_BYTES
    assert decode_seen(payload) == msg


def test_equality_and_hash() -> None:
    a, b = make_all()[2], make_all()[2]
    assert a == b and a is not b
    assert a != dataclasses.replace(a, vis=0.25)
    assert a != make_all()[3]
    with pytest.raises(TypeError):
        hash(a)


def test_truth_defaults() -> None:
    t = TruthMsg(frame=1, ts=0.0)
    assert t.robot == "sim" and t.humans == () and t.v == SCHEMA_VERSION
    assert decode_truth(encode(t)) == t
    assert make_all()[1].by_human()[7].future.shape == (0,)


def test_seen_on_the_wire() -> None:
    msg = make_all()[5]
    m = msgpack.unpackb(encode(msg), raw=False)
    assert set(m) == {"v", "robot", "frame", "ts", "humans", "det", "pos", "vel", "std", "app",
                      "born", "since"}
    assert m["v"] == SCHEMA_VERSION and m["humans"] == [3, 7] and m["det"] == [4, 1]
    assert m["born"] == [12, 100] and m["since"] == [40, 100]
    assert np.frombuffer(m["pos"], "<f4").tolist() == [1.5, -2.0, 7.25, 3.0]
    assert len(m["vel"]) == 16 and len(m["std"]) == 8 and len(m["app"]) == 24
    assert key_of(msg, "lab") == "swarm/lab/robot/r2/seen"
    empty = decode_seen(encode(make_all()[6]))
    assert empty.humans.dtype == np.int64 and empty.humans.shape == (0,)
    assert empty.pos.shape == (0, 2) and empty.app.shape == (0, 3)
    e = msgpack.unpackb(encode(make_all()[6]), raw=False)
    assert e["det"] == [] and e["pos"] == b"" and e["born"] == []


def test_frame_keypoints_travel_by_detection_row() -> None:
    m = msgpack.unpackb(encode(make_frame()), raw=False)
    assert [set(k) for k in m["kp"]] == [{"det", "kp"}] and m["kp"][0]["det"] == 0
    two = FrameMsg(robot="r1", frame=0, ts=0.0, t=0.0, pose=[0, 0, 0], cam=CAM, cls=[0, 4, 0],
                   box=np.tile([0, 0, 1, 1], (3, 1)), conf=[1, 1, 1], track=[-1, -1, -1],
                   color=np.zeros((3, 3)), kp={2: np.zeros((17, 3)), 0: np.ones((17, 3)) / 2})
    w = msgpack.unpackb(encode(two), raw=False)
    assert [k["det"] for k in w["kp"]] == [0, 2]  # increasing on the wire
    assert list(decode_frame(encode(two)).kp) == [0, 2]


def test_truth_views_on_the_wire() -> None:
    m = msgpack.unpackb(encode(make_all()[1]), raw=False)
    assert m["views"] == [{"robot": "r1", "det": [0], "human": [3]},
                          {"robot": "r2", "det": [], "human": []}]


def test_vote_n_robots() -> None:
    assert make_all()[3].n_robots == 3


def test_int_accepted_for_float_on_the_wire() -> None:
    m = msgpack.unpackb(encode(make_all()[2]))
    m["ts"], m["vis"] = 5, 1
    msg = decode_embedding(msgpack.packb(m))
    assert msg.ts == 5.0 and isinstance(msg.ts, float) and msg.vis == 1.0


def test_encode_revalidates_mutated_arrays() -> None:
    msg = make_all()[2]
    msg.emb[5] = np.nan
    with pytest.raises(CodecError) as info:
        encode(msg)
    assert info.value.reason == "nonfinite"


def test_encode_stamps_ts_and_still_validates() -> None:
    msg = make_all()[2]
    out = decode_embedding(encode(msg, ts=123.5))
    assert out.ts == 123.5 and msg.ts != 123.5  # the message itself is left as it was
    with pytest.raises(CodecError) as info:
        encode(msg, ts=-1.0)
    assert info.value.reason == "range"
    msg.emb[0] = np.inf
    with pytest.raises(CodecError):
        encode(msg, ts=124.0)


def test_encode_rejects_non_messages() -> None:
    with pytest.raises(TypeError):
        encode({"v": 1})  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        key_of("x")  # type: ignore[arg-type]


def test_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        make_all()[2].vis = 0.1  # type: ignore[misc]
