"""Key expressions and mode names."""

from __future__ import annotations

import pytest
from codec_strategies import humans, ids
from hypothesis import given, settings
from hypothesis import strategies as st

import codec
from codec import MAX_ROBOTS, CodecError, mode_name, parse_mode


def test_builders_match_mission_table() -> None:
    assert codec.alive_key("default", "r1") == "swarm/default/alive/r1"
    assert codec.frame_key("default", "r1") == "swarm/default/sim/r1/frame"
    assert codec.truth_key() == "swarm/default/sim/truth"
    assert codec.truth_key("lab") == "swarm/lab/sim/truth"
    assert codec.embedding_key("default", "r1", 3) == "swarm/default/robot/r1/embedding/3"
    assert codec.vote_key("default", "r2", 0) == "swarm/default/robot/r2/vote/0"
    assert codec.decision_key("f", "r3", 12) == "swarm/f/robot/r3/decision/12"
    assert codec.info_key("default", "r4") == "swarm/default/robot/r4/info"
    assert codec.seen_key("default", "r2") == "swarm/default/robot/r2/seen"


def test_subscriptions() -> None:
    assert codec.embedding_sub() == "swarm/default/robot/*/embedding/*"
    assert codec.embedding_sub("lab") == "swarm/lab/robot/*/embedding/*"
    assert codec.vote_sub(human=3) == "swarm/default/robot/*/vote/3"
    assert codec.decision_sub(robot="r1") == "swarm/default/robot/r1/decision/*"
    assert codec.alive_sub() == "swarm/default/alive/*"
    assert codec.frame_sub() == "swarm/default/sim/*/frame"
    assert codec.frame_sub(robot="r2") == "swarm/default/sim/r2/frame"
    assert codec.info_sub() == "swarm/default/robot/*/info"
    assert codec.seen_sub() == "swarm/default/robot/*/seen"
    assert codec.seen_sub("lab", "r3") == "swarm/lab/robot/r3/seen"
    assert codec.fleet_sub() == "swarm/default/**"


@pytest.mark.parametrize(
    ("key", "parsed"),
    [
        ("swarm/default/alive/r1", ("alive", "default", "r1", None)),
        ("swarm/default/sim/r1/frame", ("frame", "default", "r1", None)),
        ("swarm/default/sim/truth", ("truth", "default", "sim", None)),
        ("swarm/lab/robot/r1/embedding/0", ("embedding", "lab", "r1", 0)),
        ("swarm/lab/robot/r1/vote/17", ("vote", "lab", "r1", 17)),
        ("swarm/lab/robot/r1/decision/2147483647", ("decision", "lab", "r1", 2147483647)),
        ("swarm/lab/robot/r1/info", ("info", "lab", "r1", None)),
        ("swarm/lab/robot/r1/seen", ("seen", "lab", "r1", None)),
        ("swarm/default/sim/truth/frame", ("frame", "default", "truth", None)),
    ],
)
def test_parse_key(key: str, parsed: tuple) -> None:
    got = codec.parse_key(key)
    assert isinstance(got, codec.ParsedKey) and tuple(got) == parsed


@pytest.mark.parametrize(
    "key",
    [
        "", "swarm", "swarm/default", "swarm/default/alive", "swarm/default/alive/r1/x",
        "Swarm/default/alive/r1", "swarm/default/alive/*", "swarm/*/alive/r1",
        "swarm/default/robot/r1/embedding", "swarm/default/robot/r1/embedding/-1",
        "swarm/default/robot/r1/embedding/01", "swarm/default/robot/r1/embedding/1.0",
        "swarm/default/robot/r1/embedding/2147483648", "swarm/default/robot/r1/embed/1",
        "swarm/default/robot/r1/info/1", "swarm/default/robot/r1/seen/1",
        "swarm/default/robot/*/seen", "swarm/default/sim/r1", "swarm/default/sim/truth/x/y",
        "swarm/default/robot/r1/embedding/1/", "/swarm/default/alive/r1",
        "swarm/default/robot/r 1/vote/1", "swarm/default/robot/**", "swarm//alive/r1",
        None, 5, b"swarm/default/alive/r1",
    ],
)
def test_parse_key_rejects(key: object) -> None:
    with pytest.raises(CodecError) as info:
        codec.parse_key(key)
    assert info.value.reason == "key"


@pytest.mark.parametrize(
    "call",
    [
        lambda: codec.alive_key("default", "r/1"),
        lambda: codec.alive_key("", "r1"),
        lambda: codec.frame_key("default", "*"),
        lambda: codec.embedding_key("default", "r1", -1),
        lambda: codec.embedding_key("default", "r1", True),
        lambda: codec.embedding_key("default", "r1", "3"),
        lambda: codec.vote_sub(robot="**"),
        lambda: codec.embedding_sub(human=-2),
        lambda: codec.info_key("a" * 33, "r1"),
        lambda: codec.seen_key("default", "*"),
        lambda: codec.seen_sub(robot="**"),
    ],
)
def test_builders_reject(call) -> None:
    with pytest.raises(CodecError) as info:
        call()
    assert info.value.reason == "key"


@settings(max_examples=100, deadline=None)
@given(ids, ids, humans, st.sampled_from(["embedding", "vote", "decision"]))
def test_keys_round_trip(fleet: str, robot: str, human: int, kind: str) -> None:
    build = {"embedding": codec.embedding_key, "vote": codec.vote_key,
             "decision": codec.decision_key}[kind]
    assert codec.parse_key(build(fleet, robot, human)) == (kind, fleet, robot, human)
    assert codec.parse_key(codec.frame_key(fleet, robot)) == ("frame", fleet, robot, None)
    assert codec.parse_key(codec.alive_key(fleet, robot)) == ("alive", fleet, robot, None)
    assert codec.parse_key(codec.info_key(fleet, robot)) == ("info", fleet, robot, None)
    assert codec.parse_key(codec.seen_key(fleet, robot)) == ("seen", fleet, robot, None)


def test_modes() -> None:
    assert parse_mode("ego") == 1
    assert parse_mode("collective-3") == 3
    assert mode_name(1) == "ego"
    assert mode_name(4) == "collective-4"
    for n in range(1, MAX_ROBOTS + 1):
        assert parse_mode(mode_name(n)) == n
    for bad in ["", "EGO", "collective-", "collective-1", "collective-0", "collective-03",
                "collective--2", "collective-2 ", "collective-257", "collective-x", "ego2"]:
        with pytest.raises(CodecError) as info:
            parse_mode(bad)
        assert info.value.reason == "range", bad
    for bad_type in [None, 2, b"ego"]:
        with pytest.raises(CodecError) as info:
            parse_mode(bad_type)
        assert info.value.reason == "schema"
    for bad_n in [0, -1, MAX_ROBOTS + 1]:
        with pytest.raises(CodecError) as info:
            mode_name(bad_n)
        assert info.value.reason == "range"
    with pytest.raises(CodecError):
        mode_name(True)
