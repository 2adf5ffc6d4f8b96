import re

import numpy as np
import pytest

from sim_bridge.true_state import POSTURES, record, record_tracks
from sim_bridge.world import World
from swarm.seeds import episode_seeds, repeat_seed
from swarm.studies.ceiling import CeilingConfig, Track, run_ceiling, windows
from swarm.window import WindowConfig


def test_tracks_hold_every_block_of_every_frame():
    world = World(3)
    (track,) = record_tracks(world, 4, 3.0)
    dims = {k: v.shape[1] for k, v in track.blocks.items()}
    assert dims == {"position": 6, "heading": 4, "motion": 2, "posture": len(POSTURES)}
    assert all(v.shape[0] == 30 for v in track.blocks.values())
    np.testing.assert_array_equal(track.blocks["posture"].sum(axis=1), 1.0)
    heading = track.blocks["heading"]
    np.testing.assert_allclose(heading[:, 0] ** 2 + heading[:, 1] ** 2, 1.0, atol=1e-5)
    assert set(np.unique(track.labels)) <= {0, 1, 2, 3}


def test_windows_look_back_with_the_banks_stride_and_pad_the_start_with_zeros():
    x = np.arange(1, 13, dtype=np.float32)[:, None]          # frame k carries the value k + 1
    track = Track({"position": x}, np.zeros(12, dtype=np.int64))
    xs, ys = windows([track], ["position"], WindowConfig(window_s=0.6, frames=3))
    assert xs.shape == (12, 3, 1) and ys.shape == (12,)
    # stride 2: frames t-4, t-2, t
    np.testing.assert_array_equal(xs[10, :, 0].numpy(), [7, 9, 11])
    np.testing.assert_array_equal(xs[1, :, 0].numpy(), [0, 0, 2])


def test_config_rejects_shared_seeds_and_empty_sizes():
    with pytest.raises(ValueError):
        CeilingConfig(train_seed=5, test_seed=5)
    with pytest.raises(ValueError):
        CeilingConfig(train_episodes=())
    with pytest.raises(ValueError):
        CeilingConfig(feature_sets=(("position", "gaze"),))
    with pytest.raises(ValueError):
        CeilingConfig(repeats=0)


def test_repeat_seeds_differ_and_the_first_is_the_single_run_seed():
    single = int(np.random.SeedSequence([0, 40, 3]).generate_state(1)[0])
    seeds = [repeat_seed(0, 40, 3, r) for r in range(4)]
    assert seeds[0] == single
    assert len(set(seeds)) == 4


def test_repeats_report_the_mean_and_range_of_differently_initialised_grus():
    cfg = CeilingConfig(scenario=1, seconds=10.0, train_episodes=(3,), test_episodes=1,
                        epochs=1, max_steps_per_epoch=2, repeats=3,
                        feature_sets=(("position",),))
    (row,) = run_ceiling(cfg, record)
    accs = row["accuracies"]
    assert len(accs) == 3 and len(row["epochs"]) == 3
    assert row["accuracy"] == pytest.approx(np.mean(accs))
    assert row["accuracy_min"] == min(accs) and row["accuracy_max"] == max(accs)
    # Different initial weights give different models: some repeat scores differently.
    assert len(set(accs)) > 1, accs


def test_a_tiny_ceiling_learns_more_than_the_commonest_label():
    cfg = CeilingConfig(scenario=1, seconds=30.0, train_episodes=(8,), test_episodes=3,
                        epochs=4, max_steps_per_epoch=40,
                        feature_sets=(("position", "heading", "motion"),))
    (row,) = run_ceiling(cfg, record)
    assert row["features"] == "position+heading+motion" and row["train_episodes"] == 8
    world = World(1)
    labels = np.concatenate([t.labels for s in episode_seeds(cfg.test_seed, 3)
                             for t in record_tracks(world, s, cfg.seconds)])
    commonest = np.bincount(labels).max() / len(labels)
    assert row["accuracy"] > commonest + 0.2, (row["accuracy"], commonest)


def test_eval_ceiling_prints_one_row_per_feature_set_and_writes_json(tmp_path, capsys):
    import json

    from swarm_cli.main import main

    assert main(["eval", "ceiling", "--train-episodes", "1"]) == 2
    out = tmp_path / "ceiling.json"
    assert main(["eval", "ceiling", "--scenario", "1", "--episodes", "1", "--train-episodes",
                 "3", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| position+heading+motion+posture |" in table and "3 episodes" in table
    rows = json.loads(out.read_text())["rows"]
    assert [r["train_episodes"] for r in rows] == [3] * 4
    assert all(0.0 <= r["accuracy"] <= 1.0 for r in rows)


def test_eval_ceiling_with_repeats_prints_mean_and_range(capsys):
    from swarm_cli.main import main

    assert main(["eval", "ceiling", "--scenario", "1", "--episodes", "1", "--train-episodes",
                 "2", "--repeats", "2"]) == 0
    table = capsys.readouterr().out
    assert "mean (min-max) of 2 GRUs" in table
    row = next(line for line in table.splitlines() if line.startswith("| position |"))
    assert re.fullmatch(r"\| position \| \d+\.\d \(\d+\.\d-\d+\.\d\) \|", row), row
    assert main(["eval", "ceiling", "--repeats", "0"]) == 2
