import math

import numpy as np
import pytest
import torch

from swarm.evaluate import METRICS, evaluate, predict_episode
from swarm.peer_sampling import sample_peer_mask
from swarm.train import MIN_MOTION_M, TrainConfig, motion_targets, train_bank
from tests.swarm.conftest import TINY


def test_evaluate_reports_every_metric(tiny_bank, episodes):
    res = evaluate(tiny_bank, episodes["test"])
    for m in METRICS:
        assert m in res
        assert math.isnan(res[m]) or 0.0 <= res[m] <= 1.0
    assert res["robot_frames"] > 0 and res["collective_frames"] > 0
    p = predict_episode(tiny_bank, episodes["test"][0])
    assert np.all((p.vote >= 0) == p.seen)
    assert np.all(p.collective[..., 0][p.n_robots >= 2] >= 0)


def test_training_is_reproducible(episodes):
    cfg = TrainConfig(seed=5, gcn_epochs=1, gru_epochs=1, cnn_epochs=1, max_steps_per_epoch=2,
                      progress=False)
    a = train_bank(episodes["train"][:2], episodes["val"], TINY, cfg)
    b = train_bank(episodes["train"][:2], episodes["val"], TINY, cfg)
    for (k, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        assert np.array_equal(x.numpy(), y.numpy()), k
    # Training flushes subnormal floats to zero, and must leave the FPU mode as it found it.
    tiny = np.finfo(np.float32).smallest_subnormal
    assert np.float32(tiny) * np.float32(1.0) > 0
    assert float(torch.tensor([tiny]) * 1.0) > 0


def test_motion_targets_point_along_the_walk_and_only_while_walking():
    # One human: 4 frames east at 0.1 m per frame, then 2 frames north, then standing.
    steps = [(0, 0), (0.1, 0), (0.2, 0), (0.3, 0), (0.3, 0.1), (0.3, 0.2), (0.3, 0.2),
             (0.3, 0.2)]
    pos = np.array(steps, np.float32)[:, None, :]
    walking = np.array([True] * 6 + [True, False])[:, None]
    d, valid = motion_targets(pos, walking)
    assert d.shape == (8, 1, 2) and valid.shape == (8, 1)
    np.testing.assert_allclose(d[:3, 0], [[1, 0]] * 3, atol=1e-6)  # frame 0 copies frame 1
    np.testing.assert_allclose(d[4, 0], [0, 1], atol=1e-6)
    np.testing.assert_allclose(d[3, 0], np.array([0.1, 0.1]) / np.hypot(0.1, 0.1), atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(d[valid], axis=-1), 1.0, atol=1e-6)
    # Frame 6 is flagged walking but moves 0.0 m over its neighbours (< MIN_MOTION_M): no
    # target; frame 7 dwells.
    assert valid[:6, 0].all() and not valid[6:, 0].any()
    assert MIN_MOTION_M > 0


def test_motion_targets_shape_the_gcn_and_negative_weights_are_rejected(episodes):
    def gcn(weight: float) -> dict[str, torch.Tensor]:
        cfg = TrainConfig(seed=2, gcn_epochs=1, gru_epochs=1, cnn_epochs=1,
                          max_steps_per_epoch=2, gcn_aux_motion_weight=weight, progress=False)
        return train_bank(episodes["train"][:2], episodes["val"], TINY, cfg).gcn.state_dict()

    with_motion, without = gcn(1.0), gcn(0.0)
    assert any(not torch.equal(with_motion[k], without[k]) for k in with_motion)
    with pytest.raises(ValueError):
        TrainConfig(gcn_aux_motion_weight=-1.0)


def test_peer_mask_has_exactly_n_minus_1_peers_at_t():
    rng = np.random.default_rng(0)
    seen = np.array([[False, True, True, True], [True, False, True, False]])
    valid = np.ones((2, 4), bool)
    m = sample_peer_mask(seen, valid, np.array([0, 1]), 3, 5, rng)
    assert m.shape == (2, 4, 5)
    assert np.all((m[:, :, -1] & seen).sum(axis=1) == 2)
    assert not m[0, 0].any() and not m[1, 1].any()  # never the own robot
    with pytest.raises(ValueError):
        sample_peer_mask(seen, valid, np.array([0, 1]), 4, 5, rng)


def test_cvm_horizon_is_the_forecast_horizon_and_tuned_is_reported(episodes):
    cfg = TrainConfig(seed=1, gcn_epochs=1, gru_epochs=1, cnn_epochs=1, max_steps_per_epoch=1,
                      progress=False)
    bank = train_bank(episodes["train"][:2], episodes["val"], TINY, cfg)
    assert bank.cvm.horizon_s == pytest.approx(TINY.horizon_frames / TINY.fps)
    assert bank.cvm.tuned_horizon_s is not None
    res = evaluate(bank, episodes["test"])
    assert 0.0 <= res["cvm_tuned"] <= 1.0


def test_graphs_built_in_worker_processes_equal_those_built_here():
    from swarm.config import BankConfig
    from swarm.train import prepare
    from tests.swarm.synth import make_episode

    eps = [make_episode(seed=s, frames=30) for s in range(8)]
    here = prepare(eps, BankConfig(), workers=1)
    there = prepare(eps, BankConfig(), workers=2)
    assert len(here) == len(there) == 8
    for a, b in zip(here, there, strict=True):
        np.testing.assert_array_equal(a.graph_index, b.graph_index)
        np.testing.assert_array_equal(a.human_feat, b.human_feat)
        np.testing.assert_array_equal(a.graphs.x, b.graphs.x)
        np.testing.assert_array_equal(a.graphs.w, b.graphs.w)
        np.testing.assert_array_equal(a.kp, b.kp)
