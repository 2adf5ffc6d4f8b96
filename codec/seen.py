"""SeenMsg: the humans a robot sees in one frame and where, sent as soon as the frame arrives.

Key: swarm/<fleet>/robot/<robot>/seen. A robot that does not see a human sends no embedding
or vote for it; this small message tells the others, before the GCN runs, exactly which
embeddings and votes of this frame to wait for (silence then means "not seen", not "late").
Since schema version 2 it also carries, per listed human, what cross-robot association needs:
the detection row, the world-frame position and velocity from the robot's own (noisy) pose,
the position's uncertainty, an appearance descriptor and the frame its fleet id was minted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any, ClassVar

import numpy as np

from codec.base import WireMessage
from codec.check import F32, I64, check_f32, check_i64
from codec.constants import (
    APP_DIMS,
    MAX_DETECTIONS,
    MAX_FRAME,
    MAX_HUMAN_ID,
    POS_DIMS,
    SCHEMA_VERSION,
    VEL_DIMS,
)
from codec.errors import fail
from codec.wire import (
    decode_with,
    f32_bin,
    get_f32,
    get_float,
    get_int,
    get_int_array,
    get_str,
    open_message,
)

_KEYS = ("v", "robot", "frame", "ts", "humans", "det", "pos", "vel", "std", "app", "born", "since")


def _ints() -> I64:
    return np.zeros(0, dtype=np.int64)


def _floats(*dims: int) -> F32:
    return np.zeros((0, *dims), dtype=np.float32)


@dataclass(frozen=True, slots=True, eq=False)
class SeenMsg(WireMessage):
    """The fleet-wide ids of the K humans `robot` detects at `frame`, and per human (aligned
    with `humans`):

    humans (K,) int64 strictly increasing, K <= MAX_DETECTIONS (empty: it sees nobody);
    det (K,) int64 distinct rows of the robot's own frame detections; pos (K, 2) world x, y
    in m; vel (K, 2) m/s; std (K,) position std in m, > 0; app (K, 3) mean RGB of the box in
    [0, 1]; born (K,) frame at which that fleet id was first minted; since (K,) frame from
    which this robot's track has carried that id.
    """

    KIND: ClassVar[str] = "seen"

    robot: str
    frame: int
    ts: float
    humans: I64
    det: I64 = field(default_factory=_ints)
    pos: F32 = field(default_factory=lambda: _floats(POS_DIMS))
    vel: F32 = field(default_factory=lambda: _floats(VEL_DIMS))
    std: F32 = field(default_factory=_floats)
    app: F32 = field(default_factory=lambda: _floats(APP_DIMS))
    born: I64 = field(default_factory=_ints)
    since: I64 = field(default_factory=_ints)
    v: int = field(default=SCHEMA_VERSION, kw_only=True)

    def __post_init__(self) -> None:
        self._check_header()
        humans = check_i64(self.humans, "seen.humans", 0, MAX_HUMAN_ID, max_len=MAX_DETECTIONS)
        ids = humans.tolist()  # a few values: plain comparisons beat numpy's per-call cost
        if any(b <= a for a, b in pairwise(ids)):
            raise fail("range", "seen.humans", f"expected sorted, distinct human ids, got {ids}")
        k = len(humans)
        self._set("humans", humans)
        det = check_i64(self.det, "seen.det", 0, MAX_DETECTIONS - 1, length=k)
        if len(set(det.tolist())) != k:
            raise fail("range", "seen.det", f"expected distinct detection rows, got {det.tolist()}")
        self._set("det", det)
        self._set("pos", check_f32(self.pos, "seen.pos", (k, POS_DIMS)))
        self._set("vel", check_f32(self.vel, "seen.vel", (k, VEL_DIMS)))
        std = check_f32(self.std, "seen.std", (k,))
        if any(x <= 0 for x in std.tolist()):
            i = int(np.argmax(std <= 0))
            raise fail("range", "seen.std", f"expected values > 0, got {std[i]} at {i}")
        self._set("std", std)
        self._set("app", check_f32(self.app, "seen.app", (k, APP_DIMS), 0.0, 1.0))
        self._set("born", check_i64(self.born, "seen.born", 0, MAX_FRAME, length=k))
        self._set("since", check_i64(self.since, "seen.since", 0, MAX_FRAME, length=k))

    def to_wire(self) -> dict[str, Any]:
        return {
            **self.header(),
            "humans": self.humans.tolist(),
            "det": self.det.tolist(),
            "pos": f32_bin(self.pos),
            "vel": f32_bin(self.vel),
            "std": f32_bin(self.std),
            "app": f32_bin(self.app),
            "born": self.born.tolist(),
            "since": self.since.tolist(),
        }


def _from_map(m: dict[Any, Any]) -> SeenMsg:
    w = "seen"
    open_message(m, w, _KEYS)
    humans = get_int_array(m, "humans", w, MAX_DETECTIONS)
    k = len(humans)
    return SeenMsg(
        robot=get_str(m, "robot", w),
        frame=get_int(m, "frame", w),
        ts=get_float(m, "ts", w),
        humans=humans,
        det=get_int_array(m, "det", w, MAX_DETECTIONS),
        pos=get_f32(m, "pos", w, (k, POS_DIMS)),
        vel=get_f32(m, "vel", w, (k, VEL_DIMS)),
        std=get_f32(m, "std", w, (k,)),
        app=get_f32(m, "app", w, (k, APP_DIMS)),
        born=get_int_array(m, "born", w, MAX_DETECTIONS),
        since=get_int_array(m, "since", w, MAX_DETECTIONS),
        v=m["v"],
    )


def decode_seen(payload: bytes) -> SeenMsg:
    """Decode and validate a seen payload; raises CodecError on anything wrong."""
    return decode_with("seen", payload, _from_map)
