"""``swarm sim`` as its own process: frames of every robot and the truth, at 10 Hz."""

from __future__ import annotations

import queue
import time

import pytest

from codec import CodecError, decode_sample

from .procs import PY, endpoint, free_port, open_session, spawn

pytestmark = pytest.mark.timeout(60)


def test_sim_publishes_frames_and_truth_at_10_hz(log_dir):
    port = free_port()
    sim = spawn("sim", [PY, "-m", "swarm_cli.main", "sim", "--robots", "2", "--seconds", "2",
                       "--scenario", "1", "--seed", "4", "--wait-robots", "1", "--wait-s", "20",
                       "--no-multicast-scouting", "--listen", endpoint(port)], log_dir)
    session = None
    try:
        time.sleep(0.3)
        session = open_session(endpoint(port))
        got: queue.SimpleQueue = queue.SimpleQueue()
        sub = session.declare_subscriber(
            "swarm/default/sim/**",
            lambda s: got.put((str(s.key_expr), s.payload.to_bytes(), time.monotonic())))
        token = session.liveliness().declare_token("swarm/default/alive/r1")  # "a robot"
        rc = sim.p.wait(40)
        assert rc == 0, sim.stderr_tail()
        time.sleep(0.2)
        token.undeclare()
        sub.undeclare()
    finally:
        sim.stop()
        if session is not None:
            session.close()
    seen: dict[str, list[int]] = {}
    times = []
    while not got.empty():
        key, payload, t = got.get()
        try:
            msg = decode_sample(key, payload)
        except CodecError as exc:  # pragma: no cover - would be a bridge bug
            raise AssertionError(f"{key}: {exc}") from exc
        seen.setdefault(msg.robot, []).append(msg.frame)
        if msg.robot == "sim":
            times.append(t)
    assert sorted(seen) == ["r1", "r2", "sim"]
    for r, frames in seen.items():
        assert frames == list(range(20)), (r, frames)
    rate = (len(times) - 1) / (times[-1] - times[0])
    assert 8.0 < rate < 12.0, rate
