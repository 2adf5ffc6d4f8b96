"""Zenoh key expressions of the swarm (MISSION.md, docs/wire.md): builders and a parser.

    swarm/<fleet>/alive/<robot>                      liveliness token
    swarm/<fleet>/sim/<robot>/frame                  FrameMsg
    swarm/<fleet>/sim/truth                          TruthMsg
    swarm/<fleet>/robot/<robot>/embedding/<human>    EmbeddingMsg
    swarm/<fleet>/robot/<robot>/vote/<human>         VoteMsg
    swarm/<fleet>/robot/<robot>/decision/<human>     DecisionMsg
    swarm/<fleet>/robot/<robot>/seen                 SeenMsg (humans seen in a frame)
    swarm/<fleet>/robot/<robot>/info                 JSON queryable

Fleet names and robot ids match ID_PATTERN; humans are decimal ints without leading zeros.
Every bad argument or key raises CodecError(reason="key").
"""

from __future__ import annotations

import functools
import re
from typing import NamedTuple

from codec.constants import DEFAULT_FLEET, ID_PATTERN, MAX_HUMAN_ID, TRUTH_ROBOT
from codec.errors import CodecError

ROOT = "swarm"
WILD = "*"
KEY_KINDS = ("alive", "frame", "truth", "embedding", "vote", "decision", "seen", "info")
HUMAN_KINDS = ("embedding", "vote", "decision")

_ID = re.compile(ID_PATTERN)
_HUMAN = re.compile(r"0|[1-9][0-9]{0,9}")


class ParsedKey(NamedTuple):
    """What a key expression names. `robot` is "sim" for truth; `human` None if not per human."""

    kind: str
    fleet: str
    robot: str
    human: int | None


def _bad(text: str) -> CodecError:
    return CodecError("key", text, "key")


def _id(value: object, what: str, wild: bool = False) -> str:
    if wild and value == WILD:
        return WILD
    if not isinstance(value, str) or _ID.fullmatch(value) is None:
        raise _bad(f"{what}: expected an id matching {ID_PATTERN}, got {value!r}")
    return value


def _human(value: object, wild: bool = False) -> str:
    if wild and value == WILD:
        return WILD
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= MAX_HUMAN_ID:
        raise _bad(f"human: expected an int in [0, {MAX_HUMAN_ID}], got {value!r}")
    return str(value)


def alive_key(fleet: str, robot: str) -> str:
    """swarm/<fleet>/alive/<robot>"""
    return f"{ROOT}/{_id(fleet, 'fleet')}/alive/{_id(robot, 'robot')}"


def frame_key(fleet: str, robot: str) -> str:
    """swarm/<fleet>/sim/<robot>/frame"""
    return f"{ROOT}/{_id(fleet, 'fleet')}/sim/{_id(robot, 'robot')}/frame"


def truth_key(fleet: str = DEFAULT_FLEET) -> str:
    """swarm/<fleet>/sim/truth"""
    return f"{ROOT}/{_id(fleet, 'fleet')}/sim/truth"


def _robot_key(kind: str, fleet: str, robot: str, human: int) -> str:
    return f"{ROOT}/{_id(fleet, 'fleet')}/robot/{_id(robot, 'robot')}/{kind}/{_human(human)}"


def embedding_key(fleet: str, robot: str, human: int) -> str:
    """swarm/<fleet>/robot/<robot>/embedding/<human>"""
    return _robot_key("embedding", fleet, robot, human)


def vote_key(fleet: str, robot: str, human: int) -> str:
    """swarm/<fleet>/robot/<robot>/vote/<human>"""
    return _robot_key("vote", fleet, robot, human)


def decision_key(fleet: str, robot: str, human: int) -> str:
    """swarm/<fleet>/robot/<robot>/decision/<human>"""
    return _robot_key("decision", fleet, robot, human)


def seen_key(fleet: str, robot: str) -> str:
    """swarm/<fleet>/robot/<robot>/seen"""
    return f"{ROOT}/{_id(fleet, 'fleet')}/robot/{_id(robot, 'robot')}/seen"


def info_key(fleet: str, robot: str) -> str:
    """swarm/<fleet>/robot/<robot>/info"""
    return f"{ROOT}/{_id(fleet, 'fleet')}/robot/{_id(robot, 'robot')}/info"


# Subscriptions: robot and human default to the single-chunk wildcard "*".


def alive_sub(fleet: str = DEFAULT_FLEET) -> str:
    """swarm/<fleet>/alive/* (liveliness of every robot)."""
    return f"{ROOT}/{_id(fleet, 'fleet')}/alive/{WILD}"


def frame_sub(fleet: str = DEFAULT_FLEET, robot: str = WILD) -> str:
    """swarm/<fleet>/sim/<robot|*>/frame"""
    return f"{ROOT}/{_id(fleet, 'fleet')}/sim/{_id(robot, 'robot', wild=True)}/frame"


def _robot_sub(kind: str, fleet: str, robot: str, human: int | str) -> str:
    r = _id(robot, "robot", wild=True)
    return f"{ROOT}/{_id(fleet, 'fleet')}/robot/{r}/{kind}/{_human(human, wild=True)}"


def embedding_sub(fleet: str = DEFAULT_FLEET, robot: str = WILD, human: int | str = WILD) -> str:
    """swarm/<fleet>/robot/<robot|*>/embedding/<human|*>"""
    return _robot_sub("embedding", fleet, robot, human)


def vote_sub(fleet: str = DEFAULT_FLEET, robot: str = WILD, human: int | str = WILD) -> str:
    """swarm/<fleet>/robot/<robot|*>/vote/<human|*>"""
    return _robot_sub("vote", fleet, robot, human)


def decision_sub(fleet: str = DEFAULT_FLEET, robot: str = WILD, human: int | str = WILD) -> str:
    """swarm/<fleet>/robot/<robot|*>/decision/<human|*>"""
    return _robot_sub("decision", fleet, robot, human)


def seen_sub(fleet: str = DEFAULT_FLEET, robot: str = WILD) -> str:
    """swarm/<fleet>/robot/<robot|*>/seen"""
    return f"{ROOT}/{_id(fleet, 'fleet')}/robot/{_id(robot, 'robot', wild=True)}/seen"


def info_sub(fleet: str = DEFAULT_FLEET, robot: str = WILD) -> str:
    """swarm/<fleet>/robot/<robot|*>/info"""
    return f"{ROOT}/{_id(fleet, 'fleet')}/robot/{_id(robot, 'robot', wild=True)}/info"


def fleet_sub(fleet: str = DEFAULT_FLEET) -> str:
    """swarm/<fleet>/** (everything of one fleet)."""
    return f"{ROOT}/{_id(fleet, 'fleet')}/**"


def parse_key(key: object) -> ParsedKey:
    """(kind, fleet, robot, human|None) of a concrete key; CodecError(reason="key") otherwise."""
    if not isinstance(key, str):
        raise _bad(f"expected a str key, got {type(key).__name__}")
    return _parse_str_key(key)


# A fleet's keys are few (robots x kinds x workers) and each sample's key is parsed in the
# callback, in the loop and by the decoder: parse each once. Bounded, so that a stranger
# inventing keys only evicts; a key that fails is not kept (it raises every time).
@functools.lru_cache(maxsize=4096)
def _parse_str_key(key: str) -> ParsedKey:
    parts = key.split("/")
    if len(parts) < 4 or parts[0] != ROOT or _ID.fullmatch(parts[1]) is None:
        raise _bad(f"not a swarm key: {key!r}")
    fleet, section, rest = parts[1], parts[2], parts[3:]
    if section == "alive" and len(rest) == 1 and _ID.fullmatch(rest[0]):
        return ParsedKey("alive", fleet, rest[0], None)
    if section == "sim":
        if rest == ["truth"]:
            return ParsedKey("truth", fleet, TRUTH_ROBOT, None)
        if len(rest) == 2 and rest[1] == "frame" and _ID.fullmatch(rest[0]):
            return ParsedKey("frame", fleet, rest[0], None)
    if section == "robot" and len(rest) in (2, 3) and _ID.fullmatch(rest[0]):
        robot, kind = rest[0], rest[1]
        if len(rest) == 2 and kind in ("info", "seen"):
            return ParsedKey(kind, fleet, robot, None)
        if len(rest) == 3 and kind in HUMAN_KINDS and _HUMAN.fullmatch(rest[2]):
            human = int(rest[2])
            if human <= MAX_HUMAN_ID:
                return ParsedKey(kind, fleet, robot, human)
    raise _bad(f"not a swarm key: {key!r}")
