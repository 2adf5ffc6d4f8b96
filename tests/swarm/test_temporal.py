import numpy as np
import pytest
import torch

from swarm.nn.temporal import CollectiveGRU, EgoGRU, confidence
from swarm.window import WindowConfig


def test_shapes():
    ego = EgoGRU(hidden_dim=8, horizon_frames=10)
    assert ego(torch.zeros(3, 10, 162)).shape == (3, 11, 4)
    coll = CollectiveGRU(3, hidden_dim=8, horizon_frames=5)
    assert coll(torch.zeros(2, 10, 290)).shape == (2, 6, 4)
    with pytest.raises(ValueError):
        coll(torch.zeros(2, 10, 162))
    with pytest.raises(ValueError):
        CollectiveGRU(1)


def test_confidence_is_softmax_max():
    pred, conf, probs = confidence(torch.tensor([[0.0, 1.0, 0.0, 0.0]]))
    assert int(pred) == 1
    assert float(conf) == pytest.approx(np.e / (np.e + 3))
    assert float(probs.sum()) == pytest.approx(1.0)


@pytest.mark.parametrize(("window_s", "frames", "offsets"), [
    (2.0, 10, [-18, -16, -14, -12, -10, -8, -6, -4, -2, 0]),
    (2.0, 5, [-16, -12, -8, -4, 0]),
    (1.0, 3, [-6, -3, 0]),
    (3.0, 10, [-27, -24, -21, -18, -15, -12, -9, -6, -3, 0]),
    (1.0, 10, list(range(-9, 1))),
])
def test_window_offsets(window_s, frames, offsets):
    assert WindowConfig(window_s, frames, 10.0).offsets.tolist() == offsets


def test_window_validation():
    with pytest.raises(ValueError):
        WindowConfig(0.0, 10)
    with pytest.raises(ValueError):
        WindowConfig(2.0, 0)
