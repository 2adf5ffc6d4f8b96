"""Key expressions and mode names."""

from __future__ import annotations

import pytest
from codec_strategies import humans, ids
from hypothesis import given, settings
from hypothesis import strategies as st

from codec import (
    MAX_ROBOTS,
    CodecError,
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
    mode_name,
    parse_key,
    parse_mode,
    seen_key,
    seen_sub,
    truth_key,
    vote_key,
    vote_sub,
)


def test_builders_match_mission_table() -> None:
    assert alive_key("default", "r1") == "swarm/default/alive/r1"
    assert frame_key("default", "r1") == "swarm/default/sim/r1/frame"
    assert truth_key() == "swarm/default/sim/truth"
    assert truth_key("lab") == "swarm/lab/sim/truth"
    assert embedding_key("default", "r1", 3) == "swarm/default/robot/r1/embedding/3"
    assert vote_key("default", "r2", 0) == "swarm/default/robot/r2/vote/0"
    assert decision_key("f", "r3", 12) == "swarm/f/robot/r3/decision/12"
    assert info_key("default", "r4") == "swarm/default/robot/r4/info"
    assert seen_key("default", "r2") == "swarm/default/robot/r2/seen"


def test_subscriptions() -> None:
    assert embedding_sub() == "swarm/default/robot/*/embedding/*"
    assert embedding_sub("lab") == "swarm/lab/robot/*/embedding/*"
    assert vote_sub(human=3) == "swarm/default/robot/*/vote/3"
    assert decision_sub(robot="r1") == "swarm/default/robot/r1/decision/*"
    assert alive_sub() == "swarm/default/alive/*"
    assert frame_sub() == "swarm/default/sim/*/frame"
    assert frame_sub(robot="r2") == "swarm/default/sim/r2/frame"
    assert info_sub() == "swarm/default/robot/*/info"
    assert seen_sub() == "swarm/default/robot/*/seen"
    assert seen_sub("lab", "r3") == "swarm/lab/robot/r3/seen"
    assert fleet_sub() == "swarm/default/**"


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
    got = parse_key(key)
    assert isinstance(got, ParsedKey) and tuple(got) == parsed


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
        parse_key(key)
    assert info.value.reason == "key"


@pytest.mark.parametrize(
    "call",
    [
        lambda: alive_key("default", "r/1"),
        lambda: alive_key("", "r1"),
        lambda: frame_key("default", "*"),
        lambda: embedding_key("default", "r1", -1),
        lambda: embedding_key("default", "r1", True),
        lambda: embedding_key("default", "r1", "3"),
        lambda: vote_sub(robot="**"),
        lambda: embedding_sub(human=-2),
        lambda: info_key("a" * 33, "r1"),
        lambda: seen_key("default", "*"),
        lambda: seen_sub(robot="**"),
    ],
)
def test_builders_reject(call) -> None:
    with pytest.raises(CodecError) as info:
        call()
    assert info.value.reason == "key"


@settings(max_examples=100, deadline=None)
@given(ids, ids, humans, st.sampled_from(["embedding", "vote", "decision"]))
def test_keys_round_trip(fleet: str, robot: str, human: int, kind: str) -> None:
    build = {"embedding": embedding_key, "vote": vote_key, "decision": decision_key}[kind]
    assert parse_key(build(fleet, robot, human)) == (kind, fleet, robot, human)
    assert parse_key(frame_key(fleet, robot)) == ("frame", fleet, robot, None)
    assert parse_key(alive_key(fleet, robot)) == ("alive", fleet, robot, None)
    assert parse_key(info_key(fleet, robot)) == ("info", fleet, robot, None)
    assert parse_key(seen_key(fleet, robot)) == ("seen", fleet, robot, None)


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
