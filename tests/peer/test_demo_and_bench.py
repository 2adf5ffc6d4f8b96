"""``swarm demo`` end to end (short), and the codec part of ``swarm bench``."""

from __future__ import annotations

import json
import subprocess

import pytest

from .procs import PY, ROOT, child_env, free_port

pytestmark = pytest.mark.timeout(120)


def test_short_demo_writes_the_summary(bank_path, tmp_path):
    out = tmp_path / "demo.json"
    port = free_port()
    p = subprocess.run(
        [PY, "-m", "swarm_cli.main", "demo", "--robots", "3", "--seconds", "3", "--drop", "0.3",
         "--seed", "2", "--port", str(port), "--weights", bank_path, "--json", str(out),
         # Scored against the truth by worker id: oracle ids (the demo's default for now).
         "--ids", "oracle"],
        capture_output=True, text=True, timeout=110, env=child_env(), cwd=str(ROOT))
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert " mode none -> " in p.stdout  # mode changes printed as they happen
    assert "robot | frames" in p.stdout
    s = json.loads(out.read_text())
    for key in ("robots", "agreement", "consensus_acc", "switches", "drop", "seconds"):
        assert key in s
    assert s["drop"] == 0.3 and s["seconds"] == 3 and s["frames"] >= 25
    assert s["ids"] == "oracle" and s["pose_noise"] == [0.1, 2.0]
    assert [r["robot"] for r in s["robots"]] == ["r1", "r2", "r3"]
    for r in s["robots"]:
        for key in ("frames", "mode_frames", "acc", "consensus_acc", "dropped", "rejected",
                    "full_view_frames"):
            assert key in r
        assert r["frames"] > 0 and r["rejected"] == 0
    assert sum(r["dropped"] for r in s["robots"]) > 0
    assert all(v == 0 for v in s["exit_codes"].values()), s["exit_codes"]


def test_codec_bench_keys():
    import argparse

    from peer.bench_net import MEASUREMENTS, measure_codec

    res = measure_codec(argparse.Namespace(iters=100))
    assert set(res["encode"]) >= {"p50", "p99"} and set(res["decode"]) >= {"p50", "p99"}
    assert res["encode"]["p50"] > 0
    assert {"codec_us", "e2e_ms", "zenoh_rtt_ms"} <= set(MEASUREMENTS)


def test_rtt_pairs_a_ping_with_its_own_pong_only():
    import queue

    from peer.bench_net import _await_pong

    q: queue.SimpleQueue = queue.SimpleQueue()
    q.put((10.5, (3).to_bytes(8, "little")))  # the late pong of ping 3
    q.put((10.002, (4).to_bytes(8, "little")))
    # 10.5 is a stale timestamp: pairing it with ping 4 would give a wrong round trip.
    assert _await_pong(q, (4).to_bytes(8, "little"), 10.0, 1e9) == pytest.approx(0.002)
    assert _await_pong(q, (5).to_bytes(8, "little"), 0.0, 0.0) is None  # timed out


def test_tracking16_bench_runs_sixteen_robots_whatever_robots_says():
    import argparse

    from swarm_cli.cmd_bench import MEASUREMENTS

    args = argparse.Namespace(robots=4, seed=0, tracking_frames=3, naming="replica")
    res = MEASUREMENTS["tracking16_us"](args)
    # every robot's frame is one sample: 16 robots x 3 frames x 3 replays from fresh state
    assert res["robots"] == 16 and res["n"] == 16 * 3 * 3 and res["naming"] == "replica"
    assert 0 < res["p50"] <= res["p99"] and res["cpu_us_mean"] > 0
    args.naming = "rules"
    assert MEASUREMENTS["tracking_us"](args)["robots"] == 4
    assert MEASUREMENTS["tracking_us"](args)["naming"] == "rules"


@pytest.mark.parametrize("rate", ["0", "12"])
def test_bench_refuses_a_network_rate_out_of_range(rate, capsys):
    from swarm_cli.main import main

    assert main(["bench", "--net-rate", rate, "--only", "peer_cpu_ms"]) == 2
    assert "--net-rate must be within (0, 10] Hz" in capsys.readouterr().err


def test_the_network_run_reports_the_peers_cpu_over_its_window():
    from peer.bench_net import MEASUREMENTS, _CpuWindow

    assert "peer_cpu_ms" in MEASUREMENTS
    zero = {"loop": 0.0, "callbacks": 0.0, "zenoh_rx": 0.0, "zenoh_tx": 0.0,
            "zenoh_other": 0.0}
    samples = iter([{7: zero}, {7: {**zero, "loop": 0.6, "zenoh_rx": 0.2}}])
    now = [100.0]
    window = _CpuWindow(None, start_s=2.0, end_s=4.0, clock=lambda: now[0])
    window._sample = lambda: next(samples)  # the peers' /proc, stood in for
    for t in (0.0, 1.0, 2.0, 3.0):
        window.tick(t)
    assert window.result(4, 10.0)["per_robot_frame"] is None  # one sample only so far
    now[0] = 102.0
    window.tick(4.5)
    window.tick(5.0)  # two samples taken: no more
    out = window.result(robots=2, rate_hz=10.0)
    # 0.8 s of CPU over 2 robots x 2 s x 10 Hz = 40 robot-frames: 20 ms each
    assert out["per_robot_frame"]["total"] == pytest.approx(20.0)
    assert out["per_robot_frame"]["loop"] == pytest.approx(15.0)
    assert out["window_s"] == 2.0 and out["cores"] == pytest.approx(0.4)


def test_the_cpu_window_waits_for_the_first_decision():
    from types import SimpleNamespace

    from peer.bench_net import _decided

    peer = SimpleNamespace(events=[{"event": "start"}, {"event": "peers"}])
    swarm = SimpleNamespace(peers={"r1": peer, "r2": SimpleNamespace(events=[])})
    assert not _decided(swarm)
    peer.events.append({"event": "decision", "frame": 0})
    assert _decided(swarm)
