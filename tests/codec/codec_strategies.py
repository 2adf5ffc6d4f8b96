"""Hypothesis strategies for valid codec messages, and the wire type of every field."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from codec import (
    EMBEDDING_DIM,
    MAX_DETECTIONS,
    MAX_HUMAN_ID,
    NUM_ACTIONS,
    NUM_KEYPOINTS,
    DecisionMsg,
    EmbeddingMsg,
    FrameMsg,
    SeenMsg,
    TruthHuman,
    TruthMsg,
    TruthView,
    VoteMsg,
    mode_name,
)

ids = st.from_regex(r"[A-Za-z0-9_-]{1,32}", fullmatch=True)
humans = st.integers(0, MAX_HUMAN_ID)
frames = st.integers(0, 2**63 - 1)
stamps = st.floats(0.0, 4.0e9)
units = st.floats(0.0, 1.0)
labels = st.integers(0, NUM_ACTIONS - 1)
modes = st.one_of(st.just("ego"), st.integers(2, 256).map(mode_name))


def f32s(shape: int | tuple[int, ...], lo: float | None = None, hi: float | None = None):
    """float32 arrays of `shape` with finite values in [lo, hi]."""
    elements = st.floats(lo, hi, width=32, allow_nan=False, allow_infinity=False)
    return hnp.arrays(np.float32, shape, elements=elements)


@st.composite
def cameras(draw: st.DrawFn) -> np.ndarray:
    fx, fy = draw(st.floats(1.0, 5000.0)), draw(st.floats(1.0, 5000.0))
    cx, cy = draw(st.floats(-1e4, 1e4)), draw(st.floats(-1e4, 1e4))
    w, h = draw(st.integers(1, 8192)), draw(st.integers(1, 8192))
    mount, reach = draw(st.floats(0.0, 5.0)), draw(st.floats(0.1, 100.0))
    return np.array([fx, fy, cx, cy, w, h, mount, reach], dtype=np.float32)


@st.composite
def keypoint_sets(draw: st.DrawFn) -> np.ndarray:
    xy = draw(f32s((NUM_KEYPOINTS, 2), -1e4, 1e4))
    conf = draw(f32s((NUM_KEYPOINTS, 1), 0.0, 1.0))
    return np.concatenate([xy, conf], axis=1)


@st.composite
def frame_msgs(draw: st.DrawFn, max_detections: int = 8) -> FrameMsg:
    m = draw(st.integers(0, max_detections))
    # Persons are common, so that keypoints (keyed by person rows) get drawn often.
    cls_values = st.one_of(st.just(0), st.integers(0, 255))
    raw = draw(f32s((m, 4), -1e4, 1e4))
    box = np.stack(
        [np.minimum(raw[:, 0], raw[:, 2]), np.minimum(raw[:, 1], raw[:, 3]),
         np.maximum(raw[:, 0], raw[:, 2]), np.maximum(raw[:, 1], raw[:, 3])],
        axis=1,
    ).reshape(m, 4)
    cls = draw(st.lists(cls_values, min_size=m, max_size=m))
    persons = [i for i, c in enumerate(cls) if c == 0]
    kp_rows = draw(st.lists(st.sampled_from(persons), max_size=3, unique=True)) if persons else []
    return FrameMsg(
        robot=draw(ids),
        frame=draw(frames),
        ts=draw(stamps),
        t=draw(st.floats(0.0, 1e7)),
        pose=draw(f32s(3, -1e3, 1e3)),
        cam=draw(cameras()),
        cls=cls,
        box=box,
        conf=draw(f32s(m, 0.0, 1.0)),
        track=draw(st.lists(st.integers(-1, MAX_HUMAN_ID), min_size=m, max_size=m)),
        color=draw(f32s((m, 3), 0.0, 1.0)),
        kp={d: draw(keypoint_sets()) for d in kp_rows},
        vis=draw(units),
    )


@st.composite
def truth_views(draw: st.DrawFn) -> TruthView:
    rows = sorted(draw(st.lists(st.integers(0, MAX_DETECTIONS - 1), max_size=6, unique=True)))
    return TruthView(robot=draw(ids), det=rows,
                     human=draw(st.lists(humans, min_size=len(rows), max_size=len(rows))))


@st.composite
def truth_msgs(draw: st.DrawFn) -> TruthMsg:
    hids = draw(st.lists(humans, max_size=5, unique=True))
    views = draw(st.lists(truth_views(), max_size=4, unique_by=lambda v: v.robot))
    return TruthMsg(
        frame=draw(frames),
        ts=draw(stamps),
        humans=tuple(
            TruthHuman(
                human=h,
                pos=draw(f32s(2, -1e3, 1e3)),
                label=draw(labels),
                future=draw(st.lists(labels, max_size=50)),
            )
            for h in hids
        ),
        views=tuple(views),
    )


@st.composite
def embedding_msgs(draw: st.DrawFn) -> EmbeddingMsg:
    return EmbeddingMsg(
        robot=draw(ids), human=draw(humans), frame=draw(frames), ts=draw(stamps),
        emb=draw(f32s(EMBEDDING_DIM)), vis=draw(units),
    )


@st.composite
def distributions(draw: st.DrawFn) -> np.ndarray:
    p = np.array(draw(st.lists(st.floats(0.01, 1.0), min_size=4, max_size=4)))
    return (p / p.sum()).astype(np.float32)


@st.composite
def vote_msgs(draw: st.DrawFn) -> VoteMsg:
    return VoteMsg(
        robot=draw(ids), human=draw(humans), frame=draw(frames), ts=draw(stamps),
        pred=draw(labels), conf=draw(units), vis=draw(units), mode=draw(modes),
        probs=draw(distributions()),
    )


@st.composite
def decision_msgs(draw: st.DrawFn) -> DecisionMsg:
    voters = draw(st.lists(ids, min_size=1, max_size=5, unique=True))
    return DecisionMsg(
        robot=draw(ids), human=draw(humans), frame=draw(frames), ts=draw(stamps),
        frame_ts=draw(stamps), pred=draw(labels), mode=draw(modes), n=len(voters),
        voters=tuple(voters),
        weights=draw(f32s(4, 0.0, 10.0)),
    )


@st.composite
def seen_msgs(draw: st.DrawFn) -> SeenMsg:
    hs = draw(st.lists(humans, max_size=MAX_DETECTIONS // 16, unique=True))
    k = len(hs)
    return SeenMsg(
        robot=draw(ids), frame=draw(frames), ts=draw(stamps), humans=sorted(hs),
        det=draw(st.lists(st.integers(0, MAX_DETECTIONS - 1), min_size=k, max_size=k,
                          unique=True)),
        pos=draw(f32s((k, 2), -1e3, 1e3)), vel=draw(f32s((k, 2), -10.0, 10.0)),
        std=draw(f32s(k, 0.0009765625, 10.0)), app=draw(f32s((k, 3), 0.0, 1.0)),
        born=draw(st.lists(frames, min_size=k, max_size=k)),
        since=draw(st.lists(frames, min_size=k, max_size=k)),
    )


MESSAGES = {
    "frame": frame_msgs(),
    "truth": truth_msgs(),
    "embedding": embedding_msgs(),
    "vote": vote_msgs(),
    "decision": decision_msgs(),
    "seen": seen_msgs(),
}
any_msg = st.sampled_from(sorted(MESSAGES)).flatmap(lambda k: MESSAGES[k])

_HEADER = {"v": "int", "robot": "str", "frame": "int", "ts": "float"}
# Wire type of every top-level field: int, float, str, bin, ints, maps, strs.
FIELDS: dict[str, dict[str, str]] = {
    "frame": {
        **_HEADER, "t": "float", "pose": "bin", "cam": "bin", "cls": "ints", "box": "bin",
        "conf": "bin", "track": "ints", "color": "bin", "kp": "maps", "vis": "float",
    },
    "truth": {**_HEADER, "humans": "maps", "views": "maps"},
    "embedding": {**_HEADER, "human": "int", "emb": "bin", "vis": "float"},
    "vote": {
        **_HEADER, "human": "int", "pred": "int", "conf": "float", "vis": "float",
        "mode": "str", "probs": "bin",
    },
    "decision": {
        **_HEADER, "human": "int", "frame_ts": "float", "pred": "int", "mode": "str",
        "n": "int", "voters": "strs", "weights": "bin",
    },
    "seen": {
        **_HEADER, "humans": "ints", "det": "ints", "pos": "bin", "vel": "bin", "std": "bin",
        "app": "bin", "born": "ints", "since": "ints",
    },
}

# Values of the wrong msgpack type for each wire type.
WRONG_TYPES: dict[str, list[object]] = {
    "int": [1.5, True, "1", None, b"\x01", [1], {"a": 1}],
    "float": [True, "0.5", None, b"\x00\x00\x00\x00", [0.5], {"a": 1}],
    "str": [1, b"r1", None, ["r1"], 1.0],
    "bin": [[0.0, 1.0], "abcd", 1, None, {"a": b""}],
    "ints": [b"\x00", 1, "1", None, {"a": 1}, [True], [1.0]],
    "maps": [b"", 1, "x", None, {"a": 1}, [1], [b"x"]],
    "strs": [b"r1", "r1", 1, None, [1], [b"r1"]],
}
