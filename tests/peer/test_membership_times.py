"""Membership: a frozen peer leaves every survivor's live set within 2 s, a killed one within
0.5 s (the lease settings of peer/zenoh_args.py: 1 s lease, keep-alive every 250 ms; a killed
process's links close at once). The spec of membership is a time, so this test asserts one;
it waits on the survivors' ``peers`` events, never on a sleep."""

from __future__ import annotations

import time

import pytest

from peer.launch import Child, LocalSwarm, SwarmSpec, free_port

pytestmark = pytest.mark.timeout(180)

FROZEN_S = 2.0
KILLED_S = 0.5


def _left_at(child: Child, robot: str, after: float, timeout: float) -> float | None:
    """Unix time of ``child``'s first ``peers`` event dropping ``robot`` after ``after``."""
    deadline = time.monotonic() + timeout
    with child.cv:
        while True:
            for e in child.events:
                if (e.get("event") == "peers" and e.get("left") == robot
                        and float(e["t"]) >= after):
                    return float(e["t"])
            left = deadline - time.monotonic()
            if left <= 0 or not child.alive():
                return None
            child.cv.wait(min(left, 0.25))


def _joined(child: Child, robot: str, after: float, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    with child.cv:
        while True:
            if any(e.get("event") == "peers" and e.get("joined") == robot
                   and float(e["t"]) >= after for e in child.events):
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            child.cv.wait(min(left, 0.25))


def test_frozen_and_killed_peers_leave_the_live_sets_in_time(tmp_path, bank_path):
    from swarm.bundle import ModelBank

    weights = tmp_path / "bank.npz"
    ModelBank.load(bank_path).to_arrays().save(weights)
    port = free_port()
    swarm = LocalSwarm(SwarmSpec(robots=3, port=port, weights=str(weights), drop=0.0),
                       log_dir=tmp_path)
    try:
        assert swarm.start_peers(90) == [], swarm.peers["r1"].stderr_tail()
        r1, r2, r3 = (swarm.peers[r] for r in ("r1", "r2", "r3"))
        for c in (r1, r2):
            assert _joined(c, "r3", 0.0, 30), c.stderr_tail()
        # Frozen: its links stay open but go silent; the survivors' leases run out.
        t = time.time()
        r3.freeze()
        try:
            left = [_left_at(c, "r3", t, 10) for c in (r1, r2)]
        finally:
            r3.thaw()
        assert None not in left, left
        assert max(left) - t < FROZEN_S, [x - t for x in left]
        t_back = time.time()
        for c in (r1, r2):
            assert _joined(c, "r3", t_back, 30), c.stderr_tail()
        # Killed: the kernel closes its sockets, the survivors' links close at once.
        t = time.time()
        r3.kill()
        left = [_left_at(c, "r3", t, 10) for c in (r1, r2)]
        assert None not in left, left
        assert max(left) - t < KILLED_S, [x - t for x in left]
    finally:
        swarm.stop()
