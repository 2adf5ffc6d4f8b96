import numpy as np

from sim_bridge.episodes import EpisodeSpec, record_episode
from sim_bridge.world import World


def _episode(scenario: int, seed: int, seconds: float = 8.0, robots: int = 4):
    return record_episode(World(scenario, num_robots=robots), seed, seconds)


def test_same_seed_same_data():
    a, b = _episode(3, 42), _episode(3, 42)
    for name in ("pose", "visibility", "det_rf", "det_cls", "det_box", "det_conf", "kp",
                 "truth_pos", "truth_label"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_other_seed_other_data():
    a, b = _episode(3, 1), _episode(3, 2)
    assert not np.array_equal(a.truth_pos, b.truth_pos)


def test_adding_a_robot_does_not_change_the_workers():
    a = _episode(2, 5, robots=2)
    b = _episode(2, 5, robots=4)
    np.testing.assert_array_equal(a.truth_pos, b.truth_pos)
    np.testing.assert_array_equal(a.det_box[a.det_rf[:, 0] == 0], b.det_box[b.det_rf[:, 0] == 0])


def test_step_before_reset_is_an_error():
    w = World(1)
    try:
        w.step()
    except RuntimeError:
        return
    raise AssertionError("step() before reset() must raise")


def test_spec_validates():
    try:
        EpisodeSpec(seconds=0)
    except ValueError:
        return
    raise AssertionError("seconds=0 must be rejected")


def test_workers_alone_walk_the_episodes_walks():
    # The ceiling study steps the workers without robots or cameras: same seed, same walks.
    world = World(3, num_humans=2)
    ep = record_episode(world, 11, 8.0)
    workers = world.workers(11)
    for t in range(ep.num_frames):
        if t:
            for w in workers:
                w.step()
        states = [w.state() for w in workers]
        np.testing.assert_allclose([s.xy for s in states], ep.truth_pos[t], atol=1e-6)
        assert [s.label for s in states] == list(ep.truth_label[t])
