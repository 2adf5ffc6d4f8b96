"""SeenMsg: which humans a robot sees in one frame, sent as soon as the frame arrives.

Key: swarm/<fleet>/robot/<robot>/seen. A robot that does not see a human sends no embedding
or vote for it; this small message tells the others, before the GCN runs, exactly which
embeddings and votes of this frame to wait for (silence then means "not seen", not "late").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from codec.base import WireMessage
from codec.check import I64, check_i64
from codec.constants import MAX_DETECTIONS, MAX_HUMAN_ID, SCHEMA_VERSION
from codec.errors import fail
from codec.wire import decode_with, get_float, get_int, get_int_array, get_str, open_message

_KEYS = ("v", "robot", "frame", "ts", "humans")


@dataclass(frozen=True, slots=True, eq=False)
class SeenMsg(WireMessage):
    """The global ids of the humans `robot` detects at `frame`: int64, strictly increasing
    (sorted, no duplicates), at most MAX_DETECTIONS; empty when it sees nobody."""

    KIND: ClassVar[str] = "seen"

    robot: str
    frame: int
    ts: float
    humans: I64
    v: int = field(default=SCHEMA_VERSION, kw_only=True)

    def __post_init__(self) -> None:
        self._check_header()
        humans = check_i64(self.humans, "seen.humans", 0, MAX_HUMAN_ID, max_len=MAX_DETECTIONS)
        if humans.size > 1 and not bool((humans[1:] > humans[:-1]).all()):
            raise fail("range", "seen.humans",
                       f"expected sorted, distinct human ids, got {humans.tolist()}")
        self._set("humans", humans)

    def to_wire(self) -> dict[str, Any]:
        return {**self.header(), "humans": self.humans.tolist()}


def _from_map(m: dict[Any, Any]) -> SeenMsg:
    w = "seen"
    open_message(m, w, _KEYS)
    return SeenMsg(
        robot=get_str(m, "robot", w),
        frame=get_int(m, "frame", w),
        ts=get_float(m, "ts", w),
        humans=get_int_array(m, "humans", w, MAX_DETECTIONS),
        v=m["v"],
    )


def decode_seen(payload: bytes) -> SeenMsg:
    """Decode and validate a seen payload; raises CodecError on anything wrong."""
    return decode_with("seen", payload, _from_map)
