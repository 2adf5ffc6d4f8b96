"""DecisionMsg: a robot's local consensus over the votes it received for one human.

Key: swarm/<fleet>/robot/<robot>/decision/<human>.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from codec.base import WireMessage
from codec.check import F32, check_f32, check_float, check_id, check_int
from codec.constants import MAX_HUMAN_ID, MAX_ROBOTS, NUM_ACTIONS, SCHEMA_VERSION
from codec.errors import fail
from codec.mode import parse_mode
from codec.wire import (
    decode_with,
    f32_bin,
    get_array,
    get_f32,
    get_float,
    get_int,
    get_str,
    open_message,
    wire_type,
)

_KEYS = ("v", "robot", "human", "frame", "ts", "frame_ts", "pred", "mode", "n", "voters",
         "weights")


@dataclass(frozen=True, slots=True, eq=False)
class DecisionMsg(WireMessage):
    """Consensus action `pred` for `human`, from the votes of the n robots in `voters`.

    `mode` is the publishing robot's active model mode, `weights` the consensus weight
    w(a) of each action (non-negative, argmax is normally `pred`). `frame_ts` is the source
    timestamp of the robot's own frame the decision is about (the frame message's `ts`), `ts`
    the decision's publication time: a reader sees how old the decided frame is.
    """

    KIND: ClassVar[str] = "decision"

    robot: str
    human: int
    frame: int
    ts: float
    frame_ts: float
    pred: int
    mode: str
    n: int
    voters: tuple[str, ...]
    weights: F32
    v: int = field(default=SCHEMA_VERSION, kw_only=True)

    def __post_init__(self) -> None:
        self._check_header()
        self._set("human", check_int(self.human, "decision.human", 0, MAX_HUMAN_ID))
        self._set("frame_ts", check_float(self.frame_ts, "decision.frame_ts", 0.0))
        self._set("pred", check_int(self.pred, "decision.pred", 0, NUM_ACTIONS - 1))
        parse_mode(self.mode, "decision.mode")
        n = check_int(self.n, "decision.n", 1, MAX_ROBOTS)
        self._set("n", n)
        if not isinstance(self.voters, list | tuple):
            raise fail(
                "schema",
                "decision.voters",
                f"expected a sequence of str, got {type(self.voters).__name__}",
            )
        if len(self.voters) != n:
            raise fail("size", "decision.voters", f"expected n = {n} ids, got {len(self.voters)}")
        voters = tuple(check_id(r, f"decision.voters[{i}]") for i, r in enumerate(self.voters))
        if len(set(voters)) != len(voters):
            raise fail("range", "decision.voters", f"expected distinct ids, got {list(voters)}")
        self._set("voters", voters)
        self._set("weights", check_f32(self.weights, "decision.weights", (NUM_ACTIONS,), 0.0))

    def to_wire(self) -> dict[str, Any]:
        return {
            **self.header(),
            "human": self.human,
            "frame_ts": self.frame_ts,
            "pred": self.pred,
            "mode": self.mode,
            "n": self.n,
            "voters": list(self.voters),
            "weights": f32_bin(self.weights),
        }


def _from_map(m: dict[Any, Any]) -> DecisionMsg:
    w = "decision"
    open_message(m, w, _KEYS)
    voters = get_array(m, "voters", w, MAX_ROBOTS)
    for i, r in enumerate(voters):
        if type(r) is not str:
            raise fail("schema", f"{w}.voters[{i}]", f"expected str, got {wire_type(r)}")
    return DecisionMsg(
        robot=get_str(m, "robot", w),
        human=get_int(m, "human", w),
        frame=get_int(m, "frame", w),
        ts=get_float(m, "ts", w),
        frame_ts=get_float(m, "frame_ts", w),
        pred=get_int(m, "pred", w),
        mode=get_str(m, "mode", w),
        n=get_int(m, "n", w),
        voters=tuple(voters),
        weights=get_f32(m, "weights", w, (NUM_ACTIONS,)),
        v=m["v"],
    )


def decode_decision(payload: bytes) -> DecisionMsg:
    """Decode and validate a decision payload; raises CodecError on anything wrong."""
    return decode_with("decision", payload, _from_map)
