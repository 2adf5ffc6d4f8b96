"""TruthMsg: the simulator's ground truth for one frame (for scoring only).

Key: swarm/<fleet>/sim/truth. `robot` is always "sim". `views` (schema version 2) names the
true worker of each person detection of each robot's frame, so that a scorer can tell which
worker a robot's anonymous detection was.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from codec.base import WireMessage, WireValue
from codec.check import F32, I64, check_f32, check_i64, check_id, check_int, is_id
from codec.constants import (
    MAX_DETECTIONS,
    MAX_FRAME,
    MAX_FUTURE,
    MAX_HUMAN_ID,
    MAX_ROBOTS,
    MAX_TRUTH_HUMANS,
    NUM_ACTIONS,
    POS_DIMS,
    SCHEMA_VERSION,
    TRUTH_ROBOT,
)
from codec.errors import CodecError, fail
from codec.wire import (
    as_map,
    decode_with,
    expect_keys,
    f32_bin,
    get_array,
    get_f32,
    get_float,
    get_int,
    get_int_array,
    get_str,
    open_message,
    pack,
)

_KEYS = ("v", "robot", "frame", "ts", "humans", "views")
_HUMAN_KEYS = ("human", "pos", "label", "future")
_HUMAN_WHERE = "truth.human"
_VIEW_KEYS = ("robot", "det", "human")
_VIEW_WHERE = "truth.view"


@dataclass(frozen=True, slots=True, eq=False)
class TruthHuman(WireValue):
    """One human's true floor position `pos` (x_m, y_m), current action `label` (0..3) and
    the labels of the next frames `future` (int64, length 0..MAX_FUTURE)."""

    human: int
    pos: F32
    label: int
    future: I64 = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __post_init__(self) -> None:
        w = _HUMAN_WHERE
        self._set("human", check_int(self.human, f"{w}.human", 0, MAX_HUMAN_ID))
        self._set("pos", check_f32(self.pos, f"{w}.pos", (POS_DIMS,)))
        self._set("label", check_int(self.label, f"{w}.label", 0, NUM_ACTIONS - 1))
        future = check_i64(self.future, f"{w}.future", 0, NUM_ACTIONS - 1, max_len=MAX_FUTURE)
        self._set("future", future)

    def to_wire(self) -> dict[str, Any]:
        return _human_map(self.human, self.pos, self.label, self.future.tolist())


@dataclass(frozen=True, slots=True, eq=False)
class TruthView(WireValue):
    """Which worker each person detection of `robot`'s frame is: `det` (int64, strictly
    increasing row indices into that frame's detections) and `human` (the true worker id of
    each, aligned with `det`)."""

    robot: str
    det: I64 = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    human: I64 = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __post_init__(self) -> None:
        w = _VIEW_WHERE
        self._set("robot", check_id(self.robot, f"{w}.robot"))
        det = check_i64(self.det, f"{w}.det", 0, MAX_DETECTIONS - 1, max_len=MAX_DETECTIONS)
        if det.size > 1 and not bool((det[1:] > det[:-1]).all()):
            raise fail("range", f"{w}.det",
                       f"expected increasing, distinct rows, got {det.tolist()}")
        self._set("det", det)
        self._set("human", check_i64(self.human, f"{w}.human", 0, MAX_HUMAN_ID, length=len(det)))

    def to_wire(self) -> dict[str, Any]:
        return _view_map(self.robot, self.det.tolist(), self.human.tolist())


@dataclass(frozen=True, slots=True, eq=False)
class TruthMsg(WireMessage):
    """Ground truth of every human in the scene at `frame` (distinct human ids) and, per robot
    (distinct robots, at most MAX_ROBOTS), the true worker of each of its person detections."""

    KIND: ClassVar[str] = "truth"

    frame: int
    ts: float
    humans: tuple[TruthHuman, ...] = ()
    views: tuple[TruthView, ...] = ()
    robot: str = field(default=TRUTH_ROBOT, kw_only=True)
    v: int = field(default=SCHEMA_VERSION, kw_only=True)

    def __post_init__(self) -> None:
        self._check_header()
        if self.robot != TRUTH_ROBOT:
            raise fail("range", "truth.robot", f"expected {TRUTH_ROBOT!r}, got {self.robot!r}")
        if not isinstance(self.humans, list | tuple):
            raise fail(
                "schema",
                "truth.humans",
                f"expected a sequence of TruthHuman, got {type(self.humans).__name__}",
            )
        if len(self.humans) > MAX_TRUTH_HUMANS:
            raise fail(
                "size",
                "truth.humans",
                f"expected at most {MAX_TRUTH_HUMANS} humans, got {len(self.humans)}",
            )
        for i, h in enumerate(self.humans):
            if not isinstance(h, TruthHuman):
                raise fail(
                    "schema", f"truth.humans[{i}]", f"expected TruthHuman, got {type(h).__name__}"
                )
        ids = [h.human for h in self.humans]
        if len(set(ids)) != len(ids):
            raise fail("range", "truth.humans", f"expected distinct human ids, got {ids}")
        self._set("humans", tuple(self.humans))
        self._set("views", _check_views(self.views))

    def by_human(self) -> dict[int, TruthHuman]:
        """The humans keyed by id."""
        return {h.human: h for h in self.humans}

    def to_wire(self) -> dict[str, Any]:
        return _truth_map(self.v, self.frame, self.ts, [h.to_wire() for h in self.humans],
                          [v.to_wire() for v in self.views], self.robot)


# The wire maps (field order fixed), of the message classes and encode_truth's quick path.
def _human_map(human: int, pos: F32, label: int, future: list[int]) -> dict[str, Any]:
    return {"human": human, "pos": f32_bin(pos), "label": label, "future": future}


def _view_map(robot: str, det: list[int], human: list[int]) -> dict[str, Any]:
    return {"robot": robot, "det": det, "human": human}


def _truth_map(v: int, frame: int, ts: float, humans: list[dict[str, Any]],
               views: list[dict[str, Any]], robot: str = TRUTH_ROBOT) -> dict[str, Any]:
    return {"v": v, "robot": robot, "frame": frame, "ts": ts, "humans": humans,
            "views": views}


# encode_truth's fields: (human id, pos (2,) float32, label, future (F,) int64) per human,
# (robot, det (K,) int64, human (K,) int64) per view.
HumanFields = tuple[int, F32, int, I64]
ViewFields = tuple[str, I64, I64]


def encode_truth(*, frame: int, ts: float, humans: Sequence[HumanFields],
                 views: Sequence[ViewFields]) -> bytes:
    """``encode(TruthMsg(...))`` of the same fields, byte for byte, for the simulator that
    sends one per tick: fields already of the wire's types pass one quick check of the
    constructors' rules; anything else, or anything the check refuses, goes the full way
    (a bad truth raises the constructor's CodecError)."""
    if _quick_ok(frame, ts, humans, views):
        return pack(_truth_map(SCHEMA_VERSION, frame, ts,
                               [_human_map(h, p, lab, f.tolist()) for h, p, lab, f in humans],
                               [_view_map(r, d.tolist(), h.tolist()) for r, d, h in views]),
                    TruthMsg.KIND)
    return pack(truth_from_fields(frame, ts, humans, views).to_wire(), TruthMsg.KIND)


def truth_from_fields(frame: int, ts: float, humans: Sequence[HumanFields],
                      views: Sequence[ViewFields] = ()) -> TruthMsg:
    """The validated TruthMsg of ``encode_truth``'s fields."""
    return TruthMsg(frame=frame, ts=ts, humans=truth_humans(humans),
                    views=tuple(TruthView(robot=r, det=d, human=h) for r, d, h in views))


def truth_humans(humans: Sequence[HumanFields]) -> tuple[TruthHuman, ...]:
    """The validated TruthHumans of ``encode_truth``'s per-human fields."""
    return tuple(TruthHuman(human=h, pos=p, label=lab, future=f) for h, p, lab, f in humans)


def _ints(a: object, lo: int, hi: int, max_len: int) -> bool:
    """A 1-d int64 array of at most max_len values in [lo, hi]."""
    return (type(a) is np.ndarray and a.dtype == np.int64 and a.ndim == 1
            and len(a) <= max_len and (not a.size or bool(a.min() >= lo and a.max() <= hi)))


def _quick_ok(frame: object, ts: object, humans: object, views: object) -> bool:
    """True when the fields satisfy every rule of the truth constructors and are already of
    the types they would normalise them to."""
    if type(frame) is not int or not 0 <= frame <= MAX_FRAME:
        return False
    if type(ts) is not float or not 0.0 <= ts < math.inf:
        return False
    if not isinstance(humans, list | tuple) or len(humans) > MAX_TRUTH_HUMANS:
        return False
    if not isinstance(views, list | tuple) or len(views) > MAX_ROBOTS:
        return False
    ids = set()
    for item in humans:
        if type(item) is not tuple or len(item) != 4:
            return False
        h, pos, label, future = item
        if type(h) is not int or not 0 <= h <= MAX_HUMAN_ID or h in ids:
            return False
        ids.add(h)
        if type(pos) is not np.ndarray or pos.dtype != np.float32 or pos.shape != (POS_DIMS,) \
                or not np.isfinite(pos).all():
            return False
        if type(label) is not int or not 0 <= label < NUM_ACTIONS \
                or not _ints(future, 0, NUM_ACTIONS - 1, MAX_FUTURE):
            return False
    robots = set()
    for item in views:
        if type(item) is not tuple or len(item) != 3:
            return False
        robot, det, human = item
        if not is_id(robot) or robot in robots:
            return False
        robots.add(robot)
        if not _ints(det, 0, MAX_DETECTIONS - 1, MAX_DETECTIONS) \
                or not _ints(human, 0, MAX_HUMAN_ID, MAX_DETECTIONS) or len(human) != len(det):
            return False
        if det.size > 1 and not bool((det[1:] > det[:-1]).all()):
            return False
    return True


def _check_views(views: object) -> tuple[TruthView, ...]:
    if not isinstance(views, list | tuple):
        raise fail("schema", "truth.views",
                   f"expected a sequence of TruthView, got {type(views).__name__}")
    if len(views) > MAX_ROBOTS:
        raise fail("size", "truth.views", f"expected at most {MAX_ROBOTS} views, got {len(views)}")
    for i, v in enumerate(views):
        if not isinstance(v, TruthView):
            raise fail("schema", f"truth.views[{i}]", f"expected TruthView, got {type(v).__name__}")
    robots = [v.robot for v in views]
    if len(set(robots)) != len(robots):
        raise fail("range", "truth.views", f"expected distinct robots, got {robots}")
    return tuple(views)


def _human_from_map(value: object, where: str) -> TruthHuman:
    m = as_map(value, where)
    expect_keys(m, where, _HUMAN_KEYS)
    try:
        return TruthHuman(
            human=get_int(m, "human", where),
            pos=get_f32(m, "pos", where, (POS_DIMS,)),
            label=get_int(m, "label", where),
            future=get_int_array(m, "future", where, MAX_FUTURE),
        )
    except CodecError as err:
        raise err.relocated(_HUMAN_WHERE, where) from None


def _view_from_map(value: object, where: str) -> TruthView:
    m = as_map(value, where)
    expect_keys(m, where, _VIEW_KEYS)
    try:
        return TruthView(
            robot=get_str(m, "robot", where),
            det=get_int_array(m, "det", where, MAX_DETECTIONS),
            human=get_int_array(m, "human", where, MAX_DETECTIONS),
        )
    except CodecError as err:
        raise err.relocated(_VIEW_WHERE, where) from None


def _from_map(m: dict[Any, Any]) -> TruthMsg:
    w = "truth"
    open_message(m, w, _KEYS)
    humans = get_array(m, "humans", w, MAX_TRUTH_HUMANS)
    views = get_array(m, "views", w, MAX_ROBOTS)
    return TruthMsg(
        frame=get_int(m, "frame", w),
        ts=get_float(m, "ts", w),
        humans=tuple(_human_from_map(h, f"{w}.humans[{i}]") for i, h in enumerate(humans)),
        views=tuple(_view_from_map(v, f"{w}.views[{i}]") for i, v in enumerate(views)),
        robot=get_str(m, "robot", w),
        v=m["v"],
    )


def decode_truth(payload: bytes) -> TruthMsg:
    """Decode and validate a truth payload; raises CodecError on anything wrong."""
    return decode_with("truth", payload, _from_map)
