"""The generated access control compared with its specification (issue #15, item 2), then the
same block enforced by real Zenoh sessions on loopback."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from peer.fleet.policy import ALL_MESSAGES, access_control, members_in_policy, members_of

F = "swarm/default"
ROBOTS = ["r1", "r2", "r3"]


def _includes(rule: list[str], key: list[str]) -> bool:
    """Key-expression inclusion for the chunks we use (``**``, ``*``, literals)."""
    if not rule:
        return not key
    if rule[0] == "**":
        return any(_includes(rule[1:], key[i:]) for i in range(len(key) + 1))
    if not key or key[0] == "**":
        return False
    if rule[0] == "*" or rule[0] == key[0]:
        return _includes(rule[1:], key[1:])
    return False


def allowed(acl: dict[str, Any], cn: str, flow: str, message: str, key: str) -> bool:
    """Zenoh's decision for default deny: some policy of a subject naming ``cn`` holds an
    allow rule for this flow and message whose key expression includes ``key``."""
    assert acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    subjects = {s["id"] for s in acl["subjects"] if cn in s["cert_common_names"]}
    for p in acl["policies"]:
        if not subjects & set(p["subjects"]):
            continue
        for rid in p["rules"]:
            r = rules[rid]
            if (r["permission"] == "allow" and flow in r["flows"] and message in r["messages"]
                    and any(_includes(k.split("/"), key.split("/")) for k in r["key_exprs"])):
                return True
    return False


@pytest.fixture
def acl() -> dict[str, Any]:
    return access_control("default", members_of(ROBOTS))


def test_the_block_is_well_formed(acl):
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    ids = [r["id"] for r in acl["rules"]]
    assert len(ids) == len(set(ids))
    assert len({s["id"] for s in acl["subjects"]}) == len(acl["subjects"])
    assert sorted(members_in_policy(acl)) == sorted([*ROBOTS, "sim", "watch"])
    for r in acl["rules"]:
        assert set(r["messages"]) <= set(ALL_MESSAGES) and r["flows"] in (["ingress"],
                                                                            ["egress"])
        assert all(k.startswith(F + "/") for k in r["key_exprs"])


# (member, message, key, allowed?) on ingress: the specification, case by case.
SPEC = [
    # a robot puts only under its own keys
    ("r3", "put", f"{F}/robot/r3/embedding/1", True),
    ("r3", "put", f"{F}/robot/r3/vote/1", True),
    ("r3", "put", f"{F}/robot/r3/seen", True),
    ("r3", "put", f"{F}/robot/r2/vote/1", False),
    ("r3", "put", f"{F}/robot/*/vote/1", False),
    ("r3", "put", f"{F}/sim/r3/frame", False),
    ("r3", "put", f"{F}/alive/r3", False),
    ("r3", "delete", f"{F}/robot/r3/vote/1", False),
    # ... and holds only its own liveliness token
    ("r3", "liveliness_token", f"{F}/alive/r3", True),
    ("r3", "liveliness_token", f"{F}/alive/r2", False),
    ("r3", "liveliness_token", f"{F}/alive/*", False),
    # ... and answers only on its own info
    ("r3", "declare_queryable", f"{F}/robot/r3/info", True),
    ("r3", "reply", f"{F}/robot/r3/info", True),
    ("r3", "declare_queryable", f"{F}/robot/r2/info", False),
    ("r3", "reply", f"{F}/robot/r2/info", False),
    ("r3", "reply", f"{F}/robot/r3/vote/1", False),
    # sim puts only under sim/**
    ("sim", "put", f"{F}/sim/r1/frame", True),
    ("sim", "put", f"{F}/sim/truth", True),
    ("sim", "put", f"{F}/robot/r1/vote/1", False),
    ("sim", "liveliness_token", f"{F}/alive/r1", False),
    ("sim", "reply", f"{F}/robot/r1/info", False),
    # watch puts nothing and answers nothing
    ("watch", "put", f"{F}/robot/watch/vote/1", False),
    ("watch", "put", f"{F}/sim/truth", False),
    ("watch", "liveliness_token", f"{F}/alive/watch", False),
    ("watch", "declare_queryable", f"{F}/robot/r1/info", False),
    # another fleet's keys, and everything outside swarm/
    ("r3", "put", "swarm/other/robot/r3/vote/1", False),
    ("r3", "declare_subscriber", "other/**", False),
    ("sim", "put", "swarm/other/sim/truth", False),
]
# every member subscribes, scouts liveliness and queries info
for _m in [*ROBOTS, "sim", "watch"]:
    SPEC += [(_m, "declare_subscriber", f"{F}/**", True),
             (_m, "declare_subscriber", f"{F}/robot/*/embedding/*", True),
             (_m, "declare_liveliness_subscriber", f"{F}/alive/*", True),
             (_m, "liveliness_query", f"{F}/alive/*", True),
             (_m, "query", f"{F}/robot/*/info", True),
             (_m, "query", f"{F}/robot/r1/vote/1", False)]


@pytest.mark.parametrize(("member", "message", "key", "want"), SPEC)
def test_ingress_matches_the_specification(acl, member, message, key, want):
    assert allowed(acl, member, "ingress", message, key) is want


def test_strangers_get_nothing_and_members_send_only_to_members(acl):
    for m in ALL_MESSAGES:
        assert not allowed(acl, "intruder", "ingress", m, f"{F}/robot/r1/vote/1")
        assert not allowed(acl, "intruder", "egress", m, f"{F}/robot/r1/vote/1")
        assert allowed(acl, "r2", "egress", m, f"{F}/robot/r1/vote/1")
    assert not allowed(acl, "r2", "egress", "put", "swarm/other/robot/r1/vote/1")


def test_the_policy_follows_the_member_list():
    a = access_control("plant7", members_of(["x1", "x2"]))
    assert allowed(a, "x2", "ingress", "put", "swarm/plant7/robot/x2/vote/4")
    assert not allowed(a, "x2", "ingress", "put", "swarm/default/robot/x2/vote/4")
    assert not allowed(a, "r1", "ingress", "put", "swarm/plant7/robot/r1/vote/4")


# -- the same block in real Zenoh sessions ---------------------------------------------------


def _session(fleet_dir: Path, member: str, listen: list[str], connect: list[str]) -> Any:
    import zenoh

    from peer.fleet.runtime import session_config

    return zenoh.open(session_config(fleet_dir / member, listen, connect))


def _wait(cond, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return cond()


def test_zenoh_enforces_it_between_real_sessions(fleet_dir: Path):
    """r1 listens, watch and r3 and sim connect (gossip meshes them); each receiver judges by
    the certificate of the link: allowed puts, tokens and replies arrive, forbidden ones not."""
    import zenoh

    from tests.peer.procs import free_port

    hub = f"tls/127.0.0.1:{free_port()}"
    any_port = ["tls/127.0.0.1:0"]
    got: dict[str, list[str]] = {"r1": [], "watch": []}
    lock = threading.Lock()

    def rec(who: str):
        def cb(s: Any) -> None:
            with lock:
                got[who].append(str(s.key_expr))
        return cb

    r1 = _session(fleet_dir, "r1", [hub], [])
    sessions = [r1]
    try:
        remote = zenoh.Locality.REMOTE
        r1.declare_subscriber(f"{F}/**", rec("r1"), allowed_origin=remote)
        r1.declare_queryable(f"{F}/robot/r1/info", lambda q: q.reply(f"{F}/robot/r1/info",
                                                                     b"{}"))
        watch = _session(fleet_dir, "watch", any_port, [hub])
        sessions.append(watch)
        watch.declare_subscriber(f"{F}/**", rec("watch"), allowed_origin=remote)
        r3 = _session(fleet_dir, "r3", any_port, [hub])
        sim = _session(fleet_dir, "sim", any_port, [hub])
        sessions += [r3, sim]
        # r3 answers on its own info and on r2's: only the first may reach anyone.
        r3.declare_queryable(f"{F}/robot/r3/info", lambda q: q.reply(f"{F}/robot/r3/info",
                                                                     b"{}"))
        r3.declare_queryable(f"{F}/robot/r2/info", lambda q: q.reply(f"{F}/robot/r2/info",
                                                                     b"{}"))
        # Kept referenced: a dropped token is undeclared.
        tokens = [r3.liveliness().declare_token(f"{F}/alive/r3"),
                  r3.liveliness().declare_token(f"{F}/alive/r2"),
                  sim.liveliness().declare_token(f"{F}/alive/r4")]
        zids = {str(s.info.zid()) for s in (r1, r3, sim)}
        assert _wait(lambda: zids <= {str(z) for z in watch.info.peers_zid()})

        def put_all() -> None:
            r3.put(f"{F}/robot/r3/vote/1", b"ok")
            r3.put(f"{F}/robot/r2/vote/1", b"forged")
            r3.put(f"{F}/sim/r3/frame", b"forged")
            sim.put(f"{F}/sim/truth", b"ok")
            sim.put(f"{F}/robot/r1/vote/1", b"forged")
            watch.put(f"{F}/robot/watch/vote/1", b"forged")

        want = {f"{F}/robot/r3/vote/1", f"{F}/sim/truth"}
        # Declarations propagate asynchronously: put until the allowed ones arrive, then once
        # more so that every forbidden one has had links that deliver.
        assert _wait(lambda: (put_all(), want <= set(got["watch"]) and want <= set(got["r1"]))[1])
        put_all()
        time.sleep(0.3)
        with lock:
            assert set(got["watch"]) == want, got["watch"]
            assert set(got["r1"]) == want, got["r1"]
        infos = sorted(str(r.ok.key_expr) for r in watch.get(f"{F}/robot/*/info", timeout=2.0)
                       if r.ok is not None)
        assert infos == [f"{F}/robot/r1/info", f"{F}/robot/r3/info"]
        alive = sorted(str(r.ok.key_expr) for r in
                       watch.liveliness().get(f"{F}/alive/*", timeout=2.0) if r.ok is not None)
        assert alive == [f"{F}/alive/r3"]
        assert len(tokens) == 3
    finally:
        for s in reversed(sessions):
            s.close()


def test_zenoh_accepts_every_generated_config(fleet_dir: Path):
    import zenoh

    for m in ("r1", "sim", "watch"):
        conf = zenoh.Config.from_file(str(fleet_dir / m / "zenoh.json5"))
        assert json.loads(conf.get_json("access_control/default_permission")) == "deny"
        s = _session(fleet_dir, m, ["tls/127.0.0.1:0"], [])
        s.close()


def test_the_router_variant_gates_at_the_router(tmp_path: Path):
    """Members are clients of a site router: the router judges each sender by its
    certificate, the members trust what it relays."""
    import zenoh

    from peer.fleet.store import FleetSpec, init_fleet
    from tests.peer.procs import free_port

    hub = f"tls/127.0.0.1:{free_port()}"
    root = tmp_path / "routed"
    init_fleet(root, ["r1", "r2", "r3"], FleetSpec(connect=(hub,)), routers=["site"])
    zc = zenoh.Config.from_file(str(root / "r3" / "zenoh.json5"))
    assert json.loads(zc.get_json("connect/endpoints")) == [hub]
    assert json.loads(zc.get_json("mode")) == "client"
    a = access_control("default", members_of(["r1"], ["site"]))
    assert allowed(a, "site", "ingress", "put", f"{F}/robot/r1/vote/1")
    assert allowed(a, "site", "ingress", "liveliness_token", f"{F}/alive/r1")
    assert not allowed(a, "site", "ingress", "delete", f"{F}/robot/r1/vote/1")

    got: list[str] = []
    router = _session(root, "site", [hub], [])
    sessions = [router]
    try:
        watch = _session(root, "watch", [], [hub])
        r3 = _session(root, "r3", [], [hub])
        sessions += [watch, r3]
        watch.declare_subscriber(f"{F}/**", lambda s: got.append(str(s.key_expr)),
                                 allowed_origin=zenoh.Locality.REMOTE)
        q = r3.declare_queryable(f"{F}/robot/r3/info",
                                 lambda q: q.reply(f"{F}/robot/r3/info", b"{}"))
        assert _wait(lambda: (r3.put(f"{F}/robot/r3/vote/1", b"ok"),
                              f"{F}/robot/r3/vote/1" in got)[1])
        for _ in range(20):
            r3.put(f"{F}/robot/r2/vote/1", b"forged")
        r3.put(f"{F}/robot/r3/seen", b"last")
        assert _wait(lambda: f"{F}/robot/r3/seen" in got)
        assert f"{F}/robot/r2/vote/1" not in got
        assert [str(x.ok.key_expr) for x in watch.get(f"{F}/robot/*/info", timeout=2.0)
                if x.ok is not None] == [f"{F}/robot/r3/info"]
        assert {str(z) for z in watch.info.routers_zid()} == {str(router.info.zid())}
        q.undeclare()
    finally:
        for s in reversed(sessions):
            s.close()
