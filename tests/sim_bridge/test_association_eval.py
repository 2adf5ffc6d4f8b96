"""``swarm eval association``: its metrics on hand-built events, and one short real run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sim_bridge.mot_score import mot_metrics

ROOT = Path(__file__).resolve().parents[2]


def test_one_name_per_worker_everywhere_is_perfect():
    # two robots (frame ids k*2 + i), two workers named 10 and 20 by both
    ev = [(k * 2 + i, [1, 2], [10, 20]) for k in range(20) for i in range(2)]
    m = mot_metrics([ev])
    assert m == {"idf1": 1.0, "mota": 1.0, "id_switches": 0}


def test_two_robots_naming_one_worker_differently_cost_idf1_not_switches():
    ev = [(k * 2 + i, [1], [10 if i == 0 else 11]) for k in range(20) for i in range(2)]
    m = mot_metrics([ev])
    assert m["idf1"] == pytest.approx(0.5) and m["id_switches"] > 0


def test_a_swap_half_way_is_counted():
    ev = [(k, [1, 2], [10, 20] if k < 10 else [20, 10]) for k in range(20)]
    m = mot_metrics([ev])
    assert m["id_switches"] == 2 and m["idf1"] == pytest.approx(0.5)


def test_episodes_never_share_ids():
    a = [(k, [1], [10]) for k in range(10)]
    m = mot_metrics([a, a])
    assert m["idf1"] == 1.0 and m["id_switches"] == 0


@pytest.mark.timeout(300)
def test_the_command_writes_a_row_per_scenario(tmp_path, bank_path):
    out = tmp_path / "a.json"
    r = subprocess.run(
        [sys.executable, "-m", "swarm_cli.main", "eval", "association", "--episodes", "1",
         "--seconds", "6", "--humans", "2", "--scenario", "1", "--same-clothes",
         "--report-delay-ms", "200", "--weights", bank_path, "--json", str(out)],
        capture_output=True, text=True, timeout=280, cwd=str(ROOT))
    assert r.returncode == 0, r.stderr[-2000:]
    assert "| 1 |" in r.stdout
    (row,) = json.loads(out.read_text())["rows"]
    assert row["scenario"] == 1 and row["humans"] == 2 and row["same_clothes"] is True
    for k in ("idf1", "mota", "agreement", "consensus", "consensus_oracle"):
        assert 0.0 <= row[k] <= 1.0, (k, row[k])
    assert row["id_switches"] >= 0 and row["ids_minted"] >= 1
    assert row["config"]["report_delay_ms"] == 200 and "reports 200 ms late" in r.stdout
    bound = row["position_ceiling"]
    assert set(bound) == {"0.2", "0.3", "0.5"} and all(0.0 < v <= 1.0 for v in bound.values())
    assert bound["0.2"] >= bound["0.3"] >= bound["0.5"]
    assert "position alone, an ideal tracker gets IDF1" in r.stdout
    assert row["fleet_ids"] == "replica" and "fleet ids by replica" in r.stdout


def test_the_report_delay_is_whole_frames_and_refused_out_of_range(capsys):
    from sim_bridge.association_eval import AssociationEvalConfig
    from swarm_cli.main import main

    assert AssociationEvalConfig(report_delay_ms=300).report_delay_frames == 3
    assert AssociationEvalConfig(report_delay_ms=40).report_delay_frames == 0
    with pytest.raises(ValueError, match="report delay"):
        AssociationEvalConfig(report_delay_ms=-100)
    assert main(["eval", "association", "--report-delay-ms", "-100"]) == 2
    assert "report delay must be within" in capsys.readouterr().err
    with pytest.raises(ValueError, match="naming"):
        AssociationEvalConfig(naming="oracle")
