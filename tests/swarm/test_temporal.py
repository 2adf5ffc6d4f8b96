import numpy as np
import pytest
import torch

from swarm.nn.numpy_forward import NumpyWindowGRU, softmax
from swarm.nn.temporal import CollectiveGRU, EgoGRU, WindowGRU, confidence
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


@pytest.mark.parametrize("layers", [1, 2])
def test_numpy_window_gru_matches_torch(layers):
    torch.manual_seed(layers)
    model = WindowGRU(in_dim=7, hidden_dim=5, horizon_frames=3, num_layers=layers).eval()
    fast = NumpyWindowGRU(model)
    x = torch.randn(4, 6, 7)
    with torch.no_grad():
        ref = model(x).numpy()
    for i in range(4):
        np.testing.assert_allclose(fast(x[i].numpy()), ref[i], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(softmax(ref[0, 0]), torch.softmax(torch.from_numpy(ref[0, 0]),
                                                                  -1).numpy(), rtol=1e-6)
    with pytest.raises(ValueError):
        fast(np.zeros((6, 8), np.float32))
