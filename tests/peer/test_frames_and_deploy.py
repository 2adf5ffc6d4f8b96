"""No-network checks: the sim's FrameObservation -> FrameMsg and the peer's inverse agree;
the demo's scoring; the CLI flags; the deploy files parse."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from codec import decode_frame, decode_truth, encode
from peer.frames import observation_from_msg
from peer.scoring import format_table, sim_rate, summarize
from sim_bridge.bridge import FrameSource, frame_msg, truth_msg

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def world():
    from sim_bridge.world import World

    return World(scenario=3, num_robots=4, num_humans=2)


def test_frame_round_trip_through_the_wire(world):
    wf = world.reset(seed=3)
    checked = 0
    for _ in range(30):
        for obs in wf.observations:
            back = observation_from_msg(decode_frame(encode(frame_msg(obs))))
            assert back.robot == obs.robot and back.frame == obs.frame
            assert back.t_s == pytest.approx(obs.t_s)
            assert back.camera == obs.camera or np.allclose(back.camera.as_array(),
                                                            obs.camera.as_array())
            np.testing.assert_array_equal(back.classes, obs.classes)
            np.testing.assert_array_equal(back.tracks, obs.tracks)
            np.testing.assert_allclose(back.boxes_px, obs.boxes_px, rtol=1e-6)
            np.testing.assert_allclose(back.pose, obs.pose, rtol=1e-6, atol=1e-6)
            assert sorted(back.keypoints) == sorted(obs.keypoints)
            for h in obs.keypoints:
                np.testing.assert_allclose(back.keypoints[h], obs.keypoints[h], rtol=1e-6)
            assert back.visibility == pytest.approx(obs.visibility)
            assert back.humans() == obs.humans()
            checked += len(obs.classes)
        wf = world.step()
    assert checked > 0


def test_truth_carries_future_labels(world):
    src = FrameSource(world, seed=5, lookahead=4)
    wf, future = src.next()
    msg = decode_truth(encode(truth_msg(wf.frame, wf.humans, future)))
    assert msg.frame == 0 and len(msg.humans) == 2
    for th in msg.humans:
        assert len(th.future) == 4
    wf2, _ = src.next()
    assert wf2.frame == 1


def _dec(r, f, pred, seen, mode="collective-2", vote=None):
    return {"event": "decision", "robot": r, "frame": f, "human": 1, "pred": pred,
            "seen": seen, "mode": mode if seen else None, "vote": vote, "latency_ms": 5.0}


def test_scoring_of_a_tiny_run():
    truth = {0: {1: 2}, 1: {1: 2}, 2: {1: 3}}
    events = {
        "r1": [_dec("r1", 0, 2, True, vote=2), _dec("r1", 1, 2, True, vote=1),
               _dec("r1", 2, 3, True, vote=3),
               {"event": "mode", "from": "none", "to": "collective-2"},
               {"event": "mode", "from": "collective-2", "to": "ego"},
               {"event": "summary", "final": True, "dropped": 4, "rejected": 1}],
        "r2": [_dec("r2", 0, 2, True, vote=2), _dec("r2", 1, 1, False),
               {"event": "summary", "final": True, "dropped": 2, "rejected": 0}],
    }
    s = summarize(["r1", "r2"], events, truth, drop=0.3, seconds=0.3)
    r1, r2 = s["robots"]
    assert r1["frames"] == 3 and r1["consensus_acc"] == 1
    assert r1["acc"] == pytest.approx(2 / 3, abs=1e-3)
    assert r2["frames"] == 2 and r2["decided_share"] == pytest.approx(2 / 3, abs=1e-3)
    assert r1["mode_frames"] == {"collective-2": 3} and r1["switches"] == 1
    assert (r1["dropped"], r1["rejected"], r2["dropped"]) == (4, 1, 2)
    assert s["full_view"]["frames"] == 1 and r1["full_view_collective"] == 1
    assert s["agreement"] == pytest.approx(0.5, abs=1e-3)  # frame 0 agrees, frame 1 does not
    assert s["consensus_acc"] == pytest.approx(4 / 5, abs=1e-3)
    assert "r1" in format_table(s)


def test_a_run_whose_sim_fell_behind_its_clock_says_so():
    truth = {0: {1: 2}, 1: {1: 2}, 2: {1: 3}}
    events = {"r1": [_dec("r1", f, 2, True, vote=2) for f in range(3)]}
    on_time = summarize(["r1"], events, truth, drop=0.0, seconds=0.3,
                        extra=sim_rate({0: 100.0, 1: 100.1, 2: 100.2}, 10.0))
    assert on_time["sim_rate_hz"] == {"target": 10.0, "achieved": 10.0}
    assert "sim 10 of 10 Hz" in format_table(on_time)
    assert "fell behind" not in format_table(on_time)
    # The same three frames over a second: a saturated host slowed the sim to 2 Hz.
    slow = summarize(["r1"], events, truth, drop=0.0, seconds=0.3,
                     extra=sim_rate({0: 100.0, 2: 101.0, 1: 100.5}, 10.0))
    assert slow["sim_rate_hz"]["achieved"] == 2.0
    assert "fell behind its 10 Hz clock (2 Hz over the run)" in format_table(slow)
    assert sim_rate({}, 10.0)["sim_rate_hz"]["achieved"] is None
    # The sim kept its clock but the robots did not keep up.
    behind = dict(on_time, late={"after_next": 2, "dropped_late": 1, "robot_frames": 4,
                                 "share": 0.75})
    assert "75% of the robots' frames were late" in format_table(behind)


def test_paced_frames_say_once_when_they_fall_behind(caplog):
    import threading

    import sim_bridge.bridge as bridge

    times = iter([0.0, 0.05, 3.0, 3.05, 3.1])  # t0, frame 0, then 2.9 s late and later
    with caplog.at_level("WARNING", logger=bridge.log.name):
        got = list(bridge.paced_frames(4, 10.0, threading.Event(), clock=lambda: next(times)))
    assert got == [0, 1, 2, 3]  # no frame skipped
    lag = [r.getMessage() for r in caplog.records if "behind its 10 Hz clock" in r.getMessage()]
    assert lag == ["frame 1 leaves 2.9 s behind its 10 Hz clock: this host cannot keep the rate "
                   "(the frames go on, later)"]


def test_cli_parsers_have_the_contract_flags():
    from swarm_cli.main import build_parser

    for argv in (["peer", "--robot", "r1", "--fleet", "f", "--drop", "0.3", "--seed", "2",
                  "--weights", "w.pt", "--log-json", "--mode", "peer", "--connect", "tcp/a:1",
                  "--listen", "tcp/b:2", "--config", "c.json5", "--no-multicast-scouting",
                  "--cfg", "a/b:1"],
                 ["sim", "--scenario", "2", "--robots", "3", "--humans", "2", "--seconds", "5",
                  "--seed", "1", "--no-multicast-scouting", "-e", "tcp/127.0.0.1:7447"],
                 ["demo", "--robots", "4", "--humans", "1", "--scenario", "3", "--seconds",
                  "30", "--drop", "0.3", "--seed", "1", "--json", "x.json", "--port", "7447"],
                 ["watch", "--once", "-e", "tcp/127.0.0.1:7447"]):
        args = build_parser(argv).parse_args(argv)
        assert callable(args.func), argv


def test_deploy_files():
    import zenoh

    confs = sorted((ROOT / "deploy" / "zenoh").glob("*.json5"))
    assert {c.name for c in confs} >= {"peer-lan.json5", "peer-router.json5", "loopback.json5"}
    for c in confs:
        zenoh.Config.from_file(str(c))  # raises on a bad key or value
    lan = zenoh.Config.from_file(str(ROOT / "deploy/zenoh/peer-lan.json5"))
    assert json.loads(lan.get_json("scouting/multicast/enabled")) is True
    for script in ("lan-netns.sh", "run-local.sh"):
        subprocess.run(["bash", "-n", str(ROOT / "deploy" / script)], check=True)
    unit = (ROOT / "deploy/systemd/swarm-peer@.service").read_text()
    assert "ExecStart=" in unit and "--robot %i" in unit and "KillSignal=SIGINT" in unit


@pytest.mark.parametrize("given, expected", [(None, "1"), ("3", "3")])
def test_swarm_command_runs_numpy_with_one_blas_thread_unless_told(given, expected):
    # Set before NumPy loads (the robots' per-frame NumPy forward; docs/models.md, speed).
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    code = ("import swarm_cli, os, numpy; "
            "print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['MKL_NUM_THREADS'])")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=60, check=True)
    assert out.stdout.split() == [expected, "1"]
