"""End to end (issue #15, must show): a real secure robot peer; three outsiders and a member
that impersonates another robot get nothing in and nothing out, and change no counter."""

from __future__ import annotations

from pathlib import Path

import pytest

from peer.fleet.probe import MARK, Counted, intruders, run_probe
from peer.fleet.runtime import session_config
from peer.info import fetch_infos
from tests.peer.procs import PY, Child, free_port, poll_until, spawn

F = "swarm/default"


def _peer(fleet_dir: Path, robot: str, listen: str, connect: str | None, bank: str,
          log_dir: Path) -> Child:
    argv = [PY, "-m", "swarm_cli.main", "peer", "--secure", str(fleet_dir), "--robot", robot,
            "--log-json", "--summary-every", "0", "--weights", bank, "--no-multicast-scouting",
            "--listen", listen]
    if connect:
        argv += ["--connect", connect]
    return spawn(robot, argv, log_dir)


def _started(evs: list[dict]) -> bool:
    return any(e.get("event") == "start" for e in evs)


def test_outsiders_and_an_impersonator_get_nothing(fleet_dir, other_fleet_dir, bank_path,
                                                   tmp_path):
    import zenoh

    hub = f"tls/127.0.0.1:{free_port()}"
    peer = _peer(fleet_dir, "r2", hub, None, bank_path, tmp_path)
    try:
        peer.wait_for(_started, 90)
        watcher = Counted()
        with zenoh.open(session_config(fleet_dir / "watch", ["tls/127.0.0.1:0"], [hub])) as w:
            w.declare_subscriber(f"{F}/**", watcher)
            before = poll_until(lambda: fetch_infos(w, robot="r2", timeout=1.0).get("r2"), 30)
            wz = str(w.info.zid())
            res = {it.name: run_probe(it.name, it.conf, "default", watcher, it.puts,
                                      link_to=wz if it.member else None)
                   for it in intruders(fleet_dir, other_fleet_dir, hub, "default", 200)}
            after = fetch_infos(w, robot="r2", timeout=2.0)["r2"]
            # The control: a malformed vote on r3's own key does reach r2 and is counted, so
            # the unchanged counters above mean that nothing forged got through.
            with zenoh.open(session_config(fleet_dir / "r3", ["tls/127.0.0.1:0"],
                                           [hub])) as r3:
                control = poll_until(lambda: (r3.put(f"{F}/robot/r3/vote/1", MARK),
                                              fetch_infos(w, robot="r2", timeout=1.0)
                                              .get("r2", {}).get("rejected_by_reason")
                                              )[1], 30)
    finally:
        assert peer.stop() == 0

    member = res["member r3"]
    assert member.seen_by_watcher == {f"{F}/robot/r3/probe": 200, f"{F}/robot/r2/vote/1": 0}
    assert "r2" in member.info_replies
    for name in ("plain tcp", "other CA", "no client cert"):
        r = res[name]
        assert r.samples_in == 0, name
        assert r.info_replies == [], name
        assert r.seen_by_watcher == {f"{F}/robot/r2/vote/1": 0}, name
    assert before["rejected_by_reason"] == after["rejected_by_reason"] == {}
    assert before["rejected"] == after["rejected"] == 0
    # (r3 holds no token here, so the key check counts it before decoding: unknown_robot)
    assert sum(control.values()) >= 1


def test_a_peer_whose_handshakes_all_fail_says_so(fleet_dir, other_fleet_dir, bank_path,
                                                  tmp_path):
    """A peer of another CA dialling the fleet: Zenoh retries in silence, the peer does not."""
    import zenoh

    hub = f"tls/127.0.0.1:{free_port()}"
    with zenoh.open(session_config(fleet_dir / "r1", [hub], [])):
        stray = _peer(other_fleet_dir, "r2", "tls/127.0.0.1:0", hub, bank_path, tmp_path)
        try:
            stray.wait_for(_started, 90)
            line = poll_until(lambda: [ln for ln in stray.stderr_tail(4000).splitlines()
                                       if "every TLS handshake fails" in ln], 30)
        finally:
            assert stray.stop() == 0
    assert hub in line[0] and "ERROR" in line[0]


@pytest.mark.parametrize("listening", [True, False])
def test_the_diagnosis_tells_handshakes_from_nobody(listening):
    import socket

    from peer.linkwatch import diagnose

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    if listening:
        s.listen(1)
    try:
        msg = diagnose("r9", [f"tls/127.0.0.1:{port}"], multicast=False)
    finally:
        s.close()
    assert ("every TLS handshake fails" in msg) is listening
    assert ("nobody accepts" in msg) is not listening
