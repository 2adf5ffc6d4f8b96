"""Generic entry points: encode any message, decode by kind or by the key it arrived on."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from codec.constants import DEFAULT_FLEET
from codec.decision import DecisionMsg, decode_decision
from codec.embedding import EmbeddingMsg, decode_embedding
from codec.errors import CodecError, fail
from codec.frame import FrameMsg, decode_frame
from codec.keys import (
    decision_key,
    embedding_key,
    frame_key,
    parse_key,
    seen_key,
    truth_key,
    vote_key,
)
from codec.seen import SeenMsg, decode_seen
from codec.truth import TruthMsg, decode_truth
from codec.vote import VoteMsg, decode_vote
from codec.wire import pack

Message = FrameMsg | TruthMsg | EmbeddingMsg | VoteMsg | DecisionMsg | SeenMsg

MESSAGE_TYPES: dict[str, type[Message]] = {
    "frame": FrameMsg,
    "truth": TruthMsg,
    "embedding": EmbeddingMsg,
    "vote": VoteMsg,
    "decision": DecisionMsg,
    "seen": SeenMsg,
}
KINDS: tuple[str, ...] = tuple(MESSAGE_TYPES)

_DECODERS: dict[str, Callable[[bytes], Message]] = {
    "frame": decode_frame,
    "truth": decode_truth,
    "embedding": decode_embedding,
    "vote": decode_vote,
    "decision": decode_decision,
    "seen": decode_seen,
}


def encode(msg: Message, *, ts: float | None = None) -> bytes:
    """msgpack bytes of a message; with ``ts``, of the message stamped with that time.

    The message is validated again first (its arrays may have been mutated in place since
    construction), so encode never emits what decode would reject; stamping happens in that
    same pass (a publisher that takes the time just before sending pays one validation, not
    two). Raises CodecError on an invalid message, TypeError on an object that is not a message.
    """
    if type(msg) not in MESSAGE_TYPES.values():
        raise TypeError(
            f"encode: expected one of {[t.__name__ for t in _types()]}, got {type(msg).__name__}"
        )
    checked = dataclasses.replace(msg) if ts is None else dataclasses.replace(msg, ts=ts)
    return pack(checked.to_wire(), msg.KIND)


def _types() -> list[type[Message]]:
    return list(MESSAGE_TYPES.values())


def decode(kind: str, payload: bytes) -> Message:
    """Decode a payload of message kind `kind` ("frame", "truth", "embedding", "vote",
    "decision", "seen"); an unknown kind is CodecError(reason="schema")."""
    decoder = _DECODERS.get(kind) if isinstance(kind, str) else None
    if decoder is None:
        raise fail("schema", "kind", f"expected one of {list(KINDS)}, got {kind!r}")
    return decoder(payload)


def decode_sample(key: str, payload: bytes) -> Message:
    """Decode a payload by the key it arrived on and check it against the key.

    CodecError reasons: "key" if the key is not a data key of the contract (alive and info
    carry no codec payload), any decode reason, then "mismatch" if the payload's robot or
    human differs from the key's.
    """
    kind, _fleet, robot, human = parse_key(key)
    if kind not in _DECODERS:
        raise CodecError("key", f"key {key!r} carries no codec message (kind {kind!r})", "key")
    msg = _DECODERS[kind](payload)
    if msg.robot != robot:
        raise fail(
            "mismatch", f"{kind}.robot", f"expected {robot!r} from key {key!r}, got {msg.robot!r}"
        )
    msg_human = getattr(msg, "human", None)
    if human is not None and msg_human != human:
        raise fail(
            "mismatch", f"{kind}.human", f"expected {human} from key {key!r}, got {msg_human}"
        )
    return msg


def key_of(msg: Message, fleet: str = DEFAULT_FLEET) -> str:
    """The key expression a message is published on."""
    if isinstance(msg, FrameMsg):
        return frame_key(fleet, msg.robot)
    if isinstance(msg, TruthMsg):
        return truth_key(fleet)
    if isinstance(msg, EmbeddingMsg):
        return embedding_key(fleet, msg.robot, msg.human)
    if isinstance(msg, VoteMsg):
        return vote_key(fleet, msg.robot, msg.human)
    if isinstance(msg, DecisionMsg):
        return decision_key(fleet, msg.robot, msg.human)
    if isinstance(msg, SeenMsg):
        return seen_key(fleet, msg.robot)
    raise TypeError(f"key_of: expected a message, got {type(msg).__name__}")
