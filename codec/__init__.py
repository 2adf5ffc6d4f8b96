"""The msgpack wire format of the swarm: versioned, strictly validated messages and keys.

Imports nothing of the project's other packages (numpy and msgpack only). See docs/wire.md.

    msg = EmbeddingMsg(robot="r1", human=3, frame=42, ts=time.time(), emb=e, vis=0.8)
    payload = encode(msg)                         # bytes, one msgpack map
    same = decode("embedding", payload)           # or decode_embedding / decode_sample(key, ..)
    key = embedding_key("default", "r1", 3)       # swarm/default/robot/r1/embedding/3

Every rejection is a CodecError (a ValueError) with `.reason` in REASONS.
"""

from codec.api import KINDS, MESSAGE_TYPES, Message, decode, decode_sample, encode, key_of
from codec.constants import (
    DEFAULT_FLEET,
    EMBEDDING_DIM,
    ID_PATTERN,
    MAX_DETECTIONS,
    MAX_FUTURE,
    MAX_HUMAN_ID,
    MAX_KEYPOINT_SETS,
    MAX_PAYLOAD_BYTES,
    MAX_ROBOTS,
    MAX_TRUTH_HUMANS,
    NO_TRACK,
    NUM_ACTIONS,
    NUM_KEYPOINTS,
    PERSON_CLASS,
    SCHEMA_VERSION,
    TRUTH_ROBOT,
)
from codec.decision import DecisionMsg, decode_decision
from codec.embedding import EmbeddingMsg, decode_embedding
from codec.errors import REASONS, CodecError, Reason
from codec.frame import FrameMsg, decode_frame, encode_frame
from codec.keys import (
    ParsedKey,
    alive_key,
    alive_sub,
    decision_key,
    decision_sub,
    embedding_key,
    embedding_sub,
    fleet_sub,
    frame_key,
    frame_sub,
    info_key,
    info_sub,
    parse_key,
    seen_key,
    seen_sub,
    truth_key,
    vote_key,
    vote_sub,
)
from codec.mode import mode_name, parse_mode
from codec.seen import SeenMsg, decode_seen
from codec.truth import TruthHuman, TruthMsg, TruthView, decode_truth, encode_truth
from codec.vote import VoteMsg, decode_vote

__all__ = [
    "DEFAULT_FLEET",
    "EMBEDDING_DIM",
    "ID_PATTERN",
    "KINDS",
    "MAX_DETECTIONS",
    "MAX_FUTURE",
    "MAX_HUMAN_ID",
    "MAX_KEYPOINT_SETS",
    "MAX_PAYLOAD_BYTES",
    "MAX_ROBOTS",
    "MAX_TRUTH_HUMANS",
    "MESSAGE_TYPES",
    "NO_TRACK",
    "NUM_ACTIONS",
    "NUM_KEYPOINTS",
    "PERSON_CLASS",
    "REASONS",
    "SCHEMA_VERSION",
    "TRUTH_ROBOT",
    "CodecError",
    "DecisionMsg",
    "EmbeddingMsg",
    "FrameMsg",
    "Message",
    "ParsedKey",
    "Reason",
    "SeenMsg",
    "TruthHuman",
    "TruthMsg",
    "TruthView",
    "VoteMsg",
    "alive_key",
    "alive_sub",
    "decision_key",
    "decision_sub",
    "decode",
    "decode_decision",
    "decode_embedding",
    "decode_frame",
    "decode_sample",
    "decode_seen",
    "decode_truth",
    "decode_vote",
    "embedding_key",
    "embedding_sub",
    "encode",
    "encode_frame",
    "encode_truth",
    "fleet_sub",
    "frame_key",
    "frame_sub",
    "info_key",
    "info_sub",
    "key_of",
    "mode_name",
    "parse_key",
    "parse_mode",
    "seen_key",
    "seen_sub",
    "truth_key",
    "vote_key",
    "vote_sub",
]
