"""``swarm router``: a real Zenoh router that relays between two client sessions, stops
cleanly on SIGINT, and says what is wrong with bad flags."""

from __future__ import annotations

import json
import random
import subprocess
import sys
import threading

from peer.launch import Child, port_free


def _free_port() -> int:
    rng = random.Random()
    for _ in range(50):
        port = rng.randrange(30000, 60000)
        if port_free(port):
            return port
    raise RuntimeError("no free loopback port")


def _client(endpoint: str):
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", '"client"')
    c.insert_json5("connect/endpoints", json.dumps([endpoint]))
    c.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(c)


def test_router_relays_between_clients_and_stops_on_sigint(tmp_path):
    port = _free_port()
    ep = f"tcp/127.0.0.1:{port}"
    router = Child("router", [sys.executable, "-m", "swarm_cli.main", "router", "--name", "t",
                              "--log-json", "--listen", ep], None, tmp_path)
    try:
        start = router.wait_event("start", 60.0)
        assert start is not None, router.stderr_tail()
        assert start["listen"] == [ep]
        got = threading.Event()
        with _client(ep) as a, _client(ep) as b:
            sub = b.declare_subscriber("swarm/t/x", lambda s: got.set())
            for _ in range(50):  # until the subscription has reached the router
                a.put("swarm/t/x", b"1")
                if got.wait(0.1):
                    break
            sub.undeclare()
        assert got.is_set()
    finally:
        code = router.stop()
    assert code == 0
    assert router.wait_event("stop", 1.0) is not None


def test_router_bad_flags_exit_2():
    for argv, words in ((["--mode", "peer"], "a router runs in mode router"),
                        (["--secure", "/nonexistent"], "--name"),
                        (["--listen", "bogus/x"], "--listen")):
        p = subprocess.run([sys.executable, "-m", "swarm_cli.main", "router", *argv],
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 2, (argv, p.stderr)
        assert p.stderr.startswith("swarm router: ") and words in p.stderr, p.stderr
        assert "Traceback" not in p.stderr


def test_secure_router_member_resolves_and_a_robot_cannot_run_as_router(tmp_path):
    import pytest

    from peer.fleet.runtime import resolve_member
    from peer.fleet.store import FleetError, FleetSpec, init_fleet

    init_fleet(tmp_path / "f", ["r1", "r2"], FleetSpec(days=1), routers=["site1"])
    assert resolve_member(tmp_path / "f", "site1", "router").id == "site1"
    with pytest.raises(FleetError, match="not a router"):
        resolve_member(tmp_path / "f", "r1", "router")
