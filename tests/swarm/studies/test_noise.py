"""``swarm eval noise`` on a tiny run: the JSON's shape, and damage costs detections."""

from __future__ import annotations

import json

import pytest

from sim_bridge.noise_episodes import record_levels
from swarm.bundle import ModelBank
from swarm.studies.noise import (
    NOISE_LEVELS,
    ROW_KEYS,
    NoiseEvalConfig,
    noise_table_markdown,
    run_noise_eval,
)


def test_config_rejects_an_ego_robot_outside_the_swarm():
    with pytest.raises(ValueError, match="r4"):
        NoiseEvalConfig(ego_robot="r4", robots=3)


def test_tiny_noise_study_has_the_papers_rows_and_damage_fails_detections():
    # Seed 0's first seconds: the ego robot r1 sees the worker on a clean camera.
    cfg = NoiseEvalConfig(seed=0, episodes=1, seconds=3.0, workers=1,
                          levels=(NOISE_LEVELS[0], NOISE_LEVELS[-1]))
    out = run_noise_eval(ModelBank.load(), cfg, record_levels)
    json.dumps(out)  # plain JSON
    clean, worst = out["rows"]
    for row in out["rows"]:
        assert set(ROW_KEYS) | {"blur", "noise", "frames", "ego_robot"} <= set(row)
        assert row["frames"] == 30 and row["ego_robot"] == "r1"
        for k in ROW_KEYS:
            v = row[k]
            assert v is None or (0.0 <= v <= 1.0 if k != "mean_nodes" else v >= 1.0), (k, v)
        # Only r1 is damaged: its clean peers see the same at every level.
    assert clean["peers_human_detection_rate"] == worst["peers_human_detection_rate"]
    assert (worst["blur"], worst["noise"]) == (NOISE_LEVELS[-1].blur_kernel_px,
                                               NOISE_LEVELS[-1].noise_std_8bit)
    assert worst["failed_detections"] > clean["failed_detections"]
    assert worst["human_detection_rate"] < clean["human_detection_rate"]
    table = noise_table_markdown(out["rows"])
    assert "Failed detections (%)" in table and "Consensus accuracy (%)" in table
    assert len(table.splitlines()) == 2 + len(ROW_KEYS)
