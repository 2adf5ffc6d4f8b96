"""EmbeddingMsg: a robot's 128-d GNN embedding of one human for one frame.

Key: swarm/<fleet>/robot/<robot>/embedding/<human>.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from codec.base import WireMessage
from codec.check import F32, check_f32, check_int, check_unit
from codec.constants import EMBEDDING_DIM, MAX_HUMAN_ID, SCHEMA_VERSION
from codec.wire import decode_with, f32_bin, get_f32, get_float, get_int, get_str, open_message

_KEYS = ("v", "robot", "human", "frame", "ts", "emb", "vis")


@dataclass(frozen=True, slots=True, eq=False)
class EmbeddingMsg(WireMessage):
    """robot's embedding `emb` (float32, EMBEDDING_DIM) of `human` at `frame`, visibility `vis`."""

    KIND: ClassVar[str] = "embedding"

    robot: str
    human: int
    frame: int
    ts: float
    emb: F32
    vis: float
    v: int = field(default=SCHEMA_VERSION, kw_only=True)

    def __post_init__(self) -> None:
        self._check_header()
        self._set("human", check_int(self.human, "embedding.human", 0, MAX_HUMAN_ID))
        self._set("emb", check_f32(self.emb, "embedding.emb", (EMBEDDING_DIM,)))
        self._set("vis", check_unit(self.vis, "embedding.vis"))

    def to_wire(self) -> dict[str, Any]:
        return {**self.header(), "human": self.human, "emb": f32_bin(self.emb), "vis": self.vis}


def _from_map(m: dict[Any, Any]) -> EmbeddingMsg:
    w = "embedding"
    open_message(m, w, _KEYS)
    return EmbeddingMsg(
        robot=get_str(m, "robot", w),
        human=get_int(m, "human", w),
        frame=get_int(m, "frame", w),
        ts=get_float(m, "ts", w),
        emb=get_f32(m, "emb", w, (EMBEDDING_DIM,)),
        vis=get_float(m, "vis", w),
        v=m["v"],
    )


def decode_embedding(payload: bytes) -> EmbeddingMsg:
    """Decode and validate an embedding payload; raises CodecError on anything wrong."""
    return decode_with("embedding", payload, _from_map)
