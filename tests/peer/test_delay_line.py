"""The emulated slow link (``--delay-ms``): what waits, for how long, and what is shed."""

from __future__ import annotations

import json
import subprocess

import pytest

from peer.config import PeerConfig
from peer.delay_line import DelayLine
from swarm_cli.main import main

from .procs import PY, ROOT, child_env, free_port


def test_items_leave_in_order_once_their_delay_has_passed():
    line = DelayLine(0.3, max_items=10)
    assert line.next_due() is None and line.pop_due(5.0) == []
    assert line.push(["a", "b"], now=1.0) == 0
    assert line.push(["c"], now=1.1) == 0
    assert line.next_due() == pytest.approx(1.3)
    assert line.pop_due(1.29) == []
    assert line.pop_due(1.3) == ["a", "b"]
    assert line.next_due() == pytest.approx(1.4)
    assert line.pop_due(9.0) == ["c"] and len(line) == 0


def test_a_full_line_sheds_the_newest_and_says_how_many():
    line = DelayLine(1.0, max_items=3)
    assert line.push([1, 2], now=0.0) == 0
    assert line.push([3, 4, 5], now=0.1) == 2
    assert line.pop_due(2.0) == [1, 2, 3]


@pytest.mark.parametrize("ms", [-1.0, 10_001.0, float("nan")])
def test_a_delay_out_of_range_is_refused(ms, capsys):
    with pytest.raises(ValueError, match="delay"):
        PeerConfig(robot="r1", delay_ms=ms)
    assert main(["peer", "--robot", "r1", "--delay-ms", str(ms)]) == 2
    assert main(["demo", "--delay-ms", str(ms)]) == 2
    assert "--delay-ms must be within" in capsys.readouterr().err


@pytest.mark.timeout(120)
def test_robots_whose_messages_all_come_late_decide_alone_and_agree_on_the_names(
        bank_path, tmp_path):
    # 300 ms late: past the 40 ms gathering deadlines (no collective, every robot votes
    # alone) and past the fleet rules' 2-frame window, which each robot's newest `seen`
    # stretches (swarm/tracking/fleet.py, "Fresh"): the robots still agree on who is who.
    # Measured here: 0.818-0.836 over four runs; 0.727 in three with the window not
    # stretched (max_report_lag_s = 0). The names differ until the first merges.
    out = tmp_path / "demo.json"
    p = subprocess.run(
        [PY, "-m", "swarm_cli.main", "demo", "--robots", "3", "--humans", "2", "--seconds",
         "12", "--drop", "0", "--delay-ms", "300", "--port", str(free_port()), "--weights",
         bank_path, "--json", str(out), "--quiet"],
        capture_output=True, text=True, timeout=110, env=child_env(), cwd=str(ROOT))
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert "messages 300 ms late" in p.stdout
    s = json.loads(out.read_text())
    assert s["delay_ms"] == 300
    assert s["id_agreement"] is not None and s["id_agreement"] >= 0.78, s["id_agreement"]
    for r in s["robots"]:
        assert r["frames"] > 0
        assert set(r["mode_frames"]) <= {"ego"}, r["mode_frames"]
