import math

import pytest

from swarm.studies.metrics import spearman
from swarm.studies.tables import beside, clean
from swarm.studies.timeline import mode_level, parse_lines


def test_spearman_matches_hand_computation():
    # Ranks differ by d = (-1, 1, -1, 1, 0): rho = 1 - 6 * 4 / (5 * 24) = 0.8;
    # t = rho * sqrt(3 / (1 - rho^2)) = 2.3094 on 3 degrees of freedom -> two-sided p 0.1041.
    rho, p = spearman([1, 2, 3, 4, 5], [2, 1, 4, 3, 5])
    assert rho == pytest.approx(0.8)
    assert p == pytest.approx(0.1041, abs=5e-4)
    assert spearman([1, 2, 3], [3, 2, 1])[0] == pytest.approx(-1.0)
    assert all(math.isnan(v) for v in spearman([1, 2, 3], [4, 4, 4]))
    with pytest.raises(ValueError):
        spearman([1, 2, 3], [1, 2])


def test_tables_format_and_clean():
    assert beside(0.8812, 88.5) == "88.1 (88.5)"
    assert beside(float("nan"), None) == "-"
    assert clean({"a": float("nan"), "b": [0.123456]}) == {"a": None, "b": [0.1235]}


def test_timeline_parses_decisions_and_skips_bad_lines():
    lines = [
        '{"t": 1.0, "robot": "r1", "event": "decision", "human": 1, "frame": 3, "pred": 2,'
        ' "n": 3, "voters": ["r1", "r2", "r3"], "seen": true, "mode": "collective-3"}',
        '{"t": 1.1, "robot": "r1", "event": "decision", "human": 1, "frame": 4, "pred": 2,'
        ' "n": 1, "voters": ["r2"], "seen": false, "mode": null}',
        '{"t": 1.2, "robot": "r2", "event": "mode", "human": 1, "frame": 4, "from": "ego"}',
        '{"t": 1.3, "robot": "r2", "event": "decision", "human": "x", "frame": 4, "n": 1}',
        "not json at all",
        '{"t": 1.4, "robot": "r2", "event": "decision", "human": 1, "frame": 2, "n": 1,'
        ' "mode": "ego"}',
        "",
    ]
    tl = parse_lines(lines)
    assert tl.skipped == 2 and tl.other_events == 1
    assert tl.robots() == ["r1", "r2"]
    assert [(p.frame, p.mode, p.n) for p in tl.series("r1", 1)] == [
        (3, "collective-3", 3), (4, None, 1)]
    assert [mode_level(m) for m in (None, "ego", "collective-4")] == [0, 1, 4]
    with pytest.raises(ValueError):
        mode_level("telepathy")
