"""encode_frame / encode_truth: the bytes of encode(FrameMsg(...)) / encode(TruthMsg(...)),
and the constructors' errors for whatever those would refuse."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings

import codec.frame
import codec.truth
from codec import (
    NUM_KEYPOINTS,
    CodecError,
    FrameMsg,
    TruthHuman,
    TruthMsg,
    TruthView,
    decode_frame,
    encode,
    encode_frame,
    encode_truth,
)
from tests.codec.codec_strategies import frame_msgs, truth_msgs

_FRAME_FIELDS = ("robot", "frame", "ts", "t", "pose", "cam", "cls", "box", "conf", "track",
                 "color", "kp", "vis")


def _fields(msg: FrameMsg) -> dict[str, Any]:
    return {f: getattr(msg, f) for f in _FRAME_FIELDS}


def _truth_fields(msg: TruthMsg) -> dict[str, Any]:
    return {"frame": msg.frame, "ts": msg.ts,
            "humans": [(h.human, h.pos, h.label, h.future) for h in msg.humans],
            "views": [(v.robot, v.det, v.human) for v in msg.views]}


@settings(max_examples=150, deadline=None)
@given(frame_msgs())
def test_encode_frame_is_encode_of_the_message(msg: FrameMsg) -> None:
    fields = _fields(msg)
    # A constructed message's fields are of the wire's types: the quick path takes them.
    assert codec.frame._quick_ok(*fields.values())
    assert encode_frame(**fields) == encode(msg)


@settings(max_examples=150, deadline=None)
@given(truth_msgs())
def test_encode_truth_is_encode_of_the_message(msg: TruthMsg) -> None:
    fields = _truth_fields(msg)
    assert codec.truth._quick_ok(*fields.values())
    assert encode_truth(**fields) == encode(msg)


def _frame(**change: Any) -> dict[str, Any]:
    kp = np.full((NUM_KEYPOINTS, 3), 0.5, np.float32)
    base = {"robot": "r1", "frame": 3, "ts": 10.0, "t": 0.3,
            "pose": np.array([1, 2, 0.5], np.float32),
            "cam": np.array([320, 320, 320, 240, 640, 480, 1.4, 16], np.float32),
            "cls": np.array([0, 5], np.int64),
            "box": np.array([[1, 2, 30, 40], [5, 5, 9, 9]], np.float32),
            "conf": np.array([0.9, 0.4], np.float32), "track": np.array([0, -1], np.int64),
            "color": np.array([[0.1, 0.2, 0.3], [0.5, 0.5, 0.5]], np.float32),
            "kp": {0: kp}, "vis": 0.5}
    return {**base, **change}


def _bad_kp(value: float, col: int = 2) -> dict[int, np.ndarray]:
    kp = np.full((NUM_KEYPOINTS, 3), 0.5, np.float32)
    kp[4, col] = value
    return {0: kp}


def test_the_base_frame_takes_the_quick_path() -> None:
    assert codec.frame._quick_ok(*_frame().values())
    assert decode_frame(encode_frame(**_frame())) == FrameMsg(**_frame())


@pytest.mark.parametrize("change", [
    {"robot": "r/1"}, {"robot": ""}, {"frame": -1}, {"ts": float("nan")}, {"t": -0.1},
    {"vis": 1.5}, {"vis": float("nan")},
    {"pose": np.array([np.nan, 0, 0], np.float32)}, {"pose": np.zeros(2, np.float32)},
    {"cam": np.array([320, 320, 320, 240, 0, 480, 1.4, 16], np.float32)},
    {"cam": np.array([320, 320, 320, 240, 640.5, 480, 1.4, 16], np.float32)},
    {"cam": np.array([320, 320, 320, 240, 640, 480, -1, 16], np.float32)},
    {"cls": np.array([0, 300], np.int64)}, {"track": np.array([0, -2], np.int64)},
    {"conf": np.array([0.9, 1.5], np.float32)},
    {"color": np.array([[0.1, 0.2, 0.3], [0.5, -0.1, 0.5]], np.float32)},
    {"box": np.array([[31, 2, 30, 40], [5, 5, 9, 9]], np.float32)},
    {"box": np.array([[1, 2, 30, np.inf], [5, 5, 9, 9]], np.float32)},
    {"kp": {1: _bad_kp(0.5)}}, {"kp": {2: _bad_kp(0.5)}}, {"kp": _bad_kp(1.2)},
    {"kp": _bad_kp(np.nan, col=0)}, {"kp": {0: np.zeros((16, 3), np.float32)}},
])
def test_encode_frame_refuses_what_the_constructor_refuses(change: dict[str, Any]) -> None:
    fields = _frame(**change)
    with pytest.raises(CodecError) as plain:
        FrameMsg(**fields)
    with pytest.raises(CodecError) as quick:
        encode_frame(**fields)
    assert (quick.value.reason, quick.value.field) == (plain.value.reason, plain.value.field)


def test_encode_frame_of_other_types_is_still_encode_of_the_message() -> None:
    # float64 arrays, lists, numpy scalars: not the quick path, the same bytes.
    fields = _frame(pose=np.array([1, 2, 0.5]), cls=[0, 5], track=[0, -1], vis=np.float64(0.5),
                    frame=np.int64(3))
    assert not codec.frame._quick_ok(*fields.values())
    assert encode_frame(**fields) == encode(FrameMsg(**fields))


def _truth(**change: Any) -> dict[str, Any]:
    base = {"frame": 4, "ts": 10.0,
            "humans": [(1, np.array([2.0, 3.0], np.float32), 2, np.array([2, 3], np.int64))],
            "views": [("r1", np.array([0, 2], np.int64), np.array([1, 1], np.int64))]}
    return {**base, **change}


def _human(h: int = 1, pos: Any = (2.0, 3.0), label: int = 2, future: Any = (2,)) -> tuple:
    return (h, np.asarray(pos, np.float32), label, np.asarray(future, np.int64))


def _view(robot: str = "r1", det: Any = (0, 2), human: Any = (1, 1)) -> tuple:
    return (robot, np.asarray(det, np.int64), np.asarray(human, np.int64))


@pytest.mark.parametrize("change", [
    {"frame": -1}, {"ts": float("inf")},
    {"humans": [_human(), _human()]}, {"humans": [_human(label=4)]},
    {"humans": [_human(future=(0, 5))]}, {"humans": [_human(pos=(np.nan, 0))]},
    {"humans": [_human(h=-1)]},
    {"views": [_view(det=(2, 0))]}, {"views": [_view(det=(0, 0))]}, {"views": [_view(), _view()]},
    {"views": [_view(robot="r 1")]}, {"views": [_view(human=(1,))]},
    {"views": [_view(det=(0, 256))]},
])
def test_encode_truth_refuses_what_the_constructor_refuses(change: dict[str, Any]) -> None:
    fields = _truth(**change)
    with pytest.raises(CodecError) as plain:
        TruthMsg(frame=fields["frame"], ts=fields["ts"],
                 humans=tuple(TruthHuman(human=h, pos=p, label=lab, future=f)
                              for h, p, lab, f in fields["humans"]),
                 views=tuple(TruthView(robot=r, det=d, human=h) for r, d, h in fields["views"]))
    with pytest.raises(CodecError) as quick:
        encode_truth(**fields)
    assert (quick.value.reason, quick.value.field) == (plain.value.reason, plain.value.field)
    assert codec.truth._quick_ok(*_truth().values())
