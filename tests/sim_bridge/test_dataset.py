import json

import numpy as np

from sim_bridge.dataset import dataset_stats, generate_dataset, split_of
from sim_bridge.episodes import EpisodeSpec, record_episode
from sim_bridge.preview import save_preview
from sim_bridge.world import World
from swarm.data.episode import Episode, load_split


def test_episode_round_trips_through_disk(tmp_path):
    w = World(3)
    ep = record_episode(w, 11, 5.0)
    ep.save(tmp_path / "ep.npz")
    back = Episode.load(tmp_path / "ep.npz")
    assert back.meta["seed"] == 11
    for name in ("pose", "det_box", "det_track", "kp", "kp_seen", "truth_label"):
        np.testing.assert_array_equal(getattr(ep, name), getattr(back, name))


def test_observations_rebuilt_from_disk_match_the_world(tmp_path):
    # Oracle ids: episodes are keyed by the true worker, as oracle observations are.
    w = World(3, ids="oracle")
    frames = [w.reset(seed=5)] + [w.step() for _ in range(19)]
    ep = record_episode(World(3, ids="oracle"), 5, 2.0)
    for f, obs in enumerate(ep.observations()):
        for r, o in enumerate(obs):
            live = frames[f].observations[r]
            np.testing.assert_allclose(o.boxes_px, live.boxes_px, rtol=1e-6)
            np.testing.assert_array_equal(o.classes, live.classes)
            assert o.keypoints.keys() == live.keypoints.keys()


def test_dataset_splits_and_stats(tmp_path):
    spec = EpisodeSpec(scenario=2, seconds=4.0)
    generate_dataset(tmp_path, spec, 5, seed=1, workers=1, progress=False)
    sizes = {s: len(load_split(tmp_path, s)) for s in ("train", "val", "test")}
    assert sizes == {"train": 3, "val": 1, "test": 1}
    stats = dataset_stats(tmp_path)
    for key in ("episodes", "robots", "frames", "label_counts", "mean_visibility",
                "human_detection_rate", "mean_nodes"):
        assert key in stats
    assert stats["episodes"] == 5 and stats["robots"] == 4 and stats["frames"] == 200
    assert sum(stats["label_counts"]) == 200
    json.dumps(stats)


def test_same_seed_same_dataset_whatever_the_workers(tmp_path):
    spec = EpisodeSpec(scenario=1, seconds=2.0)
    generate_dataset(tmp_path / "a", spec, 3, seed=9, workers=1, progress=False)
    generate_dataset(tmp_path / "b", spec, 3, seed=9, workers=2, progress=False)
    for split in ("train", "val", "test"):
        for ea, eb in zip(load_split(tmp_path / "a", split), load_split(tmp_path / "b", split),
                          strict=True):
            np.testing.assert_array_equal(ea.det_box, eb.det_box)


def test_split_blocks():
    assert [split_of(i, 10, (0.7, 0.15, 0.15)) for i in range(10)] == \
        ["train"] * 7 + ["val"] * 2 + ["test"]


def test_preview_is_written(tmp_path):
    ep = record_episode(World(3), 1, 3.0)
    path = save_preview(ep, tmp_path / "p.png")
    assert path.stat().st_size > 10_000


def test_episodes_are_keyed_by_the_true_worker_whatever_the_ids():
    """An anonymous world records the same episode as an oracle one: det_truth re-keys it."""
    a = record_episode(World(3, 4, 2, ids="anonymous"), 8, 3.0)
    o = record_episode(World(3, 4, 2, ids="oracle"), 8, 3.0)
    for name in ("pose", "kp", "kp_seen", "truth_pos", "truth_label", "visibility"):
        np.testing.assert_array_equal(getattr(a, name), getattr(o, name), err_msg=name)
    # Person rows are in another order within a frame; the (frame, box, track) rows agree.
    def rows(ep):
        return sorted(map(tuple, np.c_[ep.det_rf, ep.det_box, ep.det_track].tolist()))
    assert rows(a) == rows(o)
    assert a.meta["pose_noise"] == [0.1, 2.0] and a.meta["generator"] == "sim_bridge-2"


def test_dataset_records_oracle_ids_with_the_pose_noise_of_the_spec(tmp_path):
    spec = EpisodeSpec(scenario=1, seconds=1.0, ids="anonymous", pose_noise_m=0.3,
                       pose_noise_deg=0.0)
    generate_dataset(tmp_path, spec, 1, seed=2, workers=1, progress=False,
                     fractions=(1.0, 0.0, 0.0))
    ep = load_split(tmp_path, "train")[0]
    assert set(ep.det_track[ep.det_cls == 0].tolist()) <= set(ep.humans)
    assert ep.meta["pose_noise"] == [0.3, 0.0]
    manifest = json.loads((tmp_path / "dataset.json").read_text())
    assert manifest["spec"]["ids"] == "anonymous" and manifest["spec"]["pose_noise_m"] == 0.3
