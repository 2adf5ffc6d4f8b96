import numpy as np
import pytest

from swarm.baselines.cvm import ConstantVelocityModel, CVMConfig, nearest_station

STATIONS = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])


def _walk(start, goal, frames, speed_mps=1.2, fps=10.0, noise=0.05, seed=0):
    rng = np.random.default_rng(seed)
    d = np.asarray(goal, float) - start
    step = d / np.linalg.norm(d) * speed_mps / fps
    return np.asarray(start, float) + step * np.arange(frames)[:, None] + rng.normal(0, noise,
                                                                                    (frames, 2))


def test_straight_walk_predicts_the_goal_station():
    meas = _walk([1.0, 1.0], [10.0, 10.0], 40)[None]
    cvm = ConstantVelocityModel(CVMConfig(horizon_s=4.0))
    pred = cvm.predict(meas, STATIONS)
    assert pred.shape == (1, 40)
    assert np.all(pred[0, 25:] == 2)  # after a settling period, heading to station 2


def test_velocity_estimate_and_gaps():
    meas = _walk([0.0, 5.0], [10.0, 5.0], 60, noise=0.0)[None].copy()
    meas[0, 20:25] = np.nan
    pos, vel = ConstantVelocityModel().track(meas)
    assert vel[0, 50, 0] == pytest.approx(1.2, abs=0.15)
    assert np.isfinite(pos[0, 22, 0])  # coasts over a short gap
    meas[0, 30:45] = np.nan
    pred = ConstantVelocityModel().predict(meas, STATIONS)
    assert np.all(pred[0, 30:45] == -1)


def test_fit_horizon_prefers_extrapolation_for_walkers():
    meas = [_walk([1.0, 5.0], [10.0, 5.0], 50, seed=s)[None] for s in range(3)]
    labels = [np.full((1, 50), 1)] * 3
    best, scores = ConstantVelocityModel().fit_horizon(meas, labels, [STATIONS] * 3)
    assert best > 0 and scores[best] >= scores[0.0]


def test_nearest_station():
    pts = np.array([[9.0, 1.0], [np.nan, np.nan]])
    assert nearest_station(pts, STATIONS, np.array([True, True])).tolist() == [1, -1]
