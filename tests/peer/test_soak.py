"""``swarm soak`` at smoke length: faults are injected, reflected, recovered and reported."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from peer.launch import free_port

pytestmark = pytest.mark.timeout(150)
ROOT = Path(__file__).resolve().parents[2]




def test_soak_kills_freezes_and_reports_each_fault(tmp_path, bank_path):
    from swarm.bundle import ModelBank

    out = tmp_path / "soak.json"
    weights = tmp_path / "bank.npz"  # torch-free peers: restarts as fast as in production
    ModelBank.load(bank_path).to_arrays().save(weights)
    # 24 s: a freeze at 6 s, a kill (and restart) at 12 s, a freeze at 18 s.
    res = subprocess.run(
        [sys.executable, "-m", "swarm_cli.main", "soak", "--minutes", "0.4", "--robots", "3",
         "--fault-every-s", "12", "--freeze-s", "2", "--sample-every-s", "2",
         "--baseline-s", "4", "--weights", str(weights), "--port", str(free_port()),
         "--log-dir", str(tmp_path / "logs"), "--json", str(out)],
        capture_output=True, text=True, timeout=140, cwd=str(ROOT))
    assert res.returncode == 0, res.stderr[-3000:]
    r = json.loads(out.read_text())
    kinds = [f["kind"] for f in r["faults"]]
    assert kinds == ["freeze", "kill", "freeze"], r["faults"]
    for f in r["faults"]:
        assert f["robot"] in ("r1", "r2", "r3")
        assert f["not_reflected_by"] == [], f  # every survivor dropped the victim
        assert f["reflected_s"] is not None and f["reflected_s"] >= 0, f
        assert f["recovered_s"] is not None and f["recovered_s"] >= 0, f  # it decided again
    killed = r["faults"][1]["robot"]
    names = {p["name"] for p in r["processes"]}
    assert {"r1", "r2", "r3", "sim", f"{killed}.1"} <= names
    assert all(p["samples"] > 0 for p in r["processes"])
    assert any(p["rss_growth"] is not None for p in r["processes"])
    assert r["tracebacks"] == 0 and r["errors"] == 0
    assert r["decisions_per_s"][0]["all"] > 0
