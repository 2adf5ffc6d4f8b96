"""VoteMsg: a robot's prediction of one human's next action, with confidence and visibility.

Key: swarm/<fleet>/robot/<robot>/vote/<human>.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from codec.base import WireMessage
from codec.check import F32, check_f32, check_int, check_unit
from codec.constants import MAX_HUMAN_ID, NUM_ACTIONS, PROBS_SUM_TOLERANCE, SCHEMA_VERSION
from codec.errors import fail
from codec.mode import parse_mode
from codec.wire import decode_with, f32_bin, get_f32, get_float, get_int, get_str, open_message

_KEYS = ("v", "robot", "human", "frame", "ts", "pred", "conf", "vis", "mode", "probs")


@dataclass(frozen=True, slots=True, eq=False)
class VoteMsg(WireMessage):
    """Prediction `pred` (action 0..3) of `human` by `robot` with the model of `mode`.

    `probs` is the model's distribution over the NUM_ACTIONS actions (sums to 1), `conf`
    the confidence used by the consensus, `vis` the robot's visibility ratio.
    """

    KIND: ClassVar[str] = "vote"

    robot: str
    human: int
    frame: int
    ts: float
    pred: int
    conf: float
    vis: float
    mode: str
    probs: F32
    v: int = field(default=SCHEMA_VERSION, kw_only=True)

    def __post_init__(self) -> None:
        self._check_header()
        self._set("human", check_int(self.human, "vote.human", 0, MAX_HUMAN_ID))
        self._set("pred", check_int(self.pred, "vote.pred", 0, NUM_ACTIONS - 1))
        self._set("conf", check_unit(self.conf, "vote.conf"))
        self._set("vis", check_unit(self.vis, "vote.vis"))
        parse_mode(self.mode, "vote.mode")
        probs = check_f32(self.probs, "vote.probs", (NUM_ACTIONS,), 0.0, 1.0)
        total = float(probs.sum(dtype=float))
        if abs(total - 1.0) > PROBS_SUM_TOLERANCE:
            raise fail("range", "vote.probs", f"expected values summing to 1, got sum {total}")
        self._set("probs", probs)

    @property
    def n_robots(self) -> int:
        """Robot count of the mode (1 for ego)."""
        return parse_mode(self.mode)

    def to_wire(self) -> dict[str, Any]:
        return {
            **self.header(),
            "human": self.human,
            "pred": self.pred,
            "conf": self.conf,
            "vis": self.vis,
            "mode": self.mode,
            "probs": f32_bin(self.probs),
        }


def _from_map(m: dict[Any, Any]) -> VoteMsg:
    w = "vote"
    open_message(m, w, _KEYS)
    return VoteMsg(
        robot=get_str(m, "robot", w),
        human=get_int(m, "human", w),
        frame=get_int(m, "frame", w),
        ts=get_float(m, "ts", w),
        pred=get_int(m, "pred", w),
        conf=get_float(m, "conf", w),
        vis=get_float(m, "vis", w),
        mode=get_str(m, "mode", w),
        probs=get_f32(m, "probs", w, (NUM_ACTIONS,)),
        v=m["v"],
    )


def decode_vote(payload: bytes) -> VoteMsg:
    """Decode and validate a vote payload; raises CodecError on anything wrong."""
    return decode_with("vote", payload, _from_map)
