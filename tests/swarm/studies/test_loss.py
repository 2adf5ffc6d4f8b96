import numpy as np

from swarm.bundle import ModelBank
from swarm.config import BankConfig
from swarm.runtime import mode_name
from swarm.studies.loss import Tally, loss_rng, run_episode
from tests.swarm.synth import make_episode

# Mode selection does not depend on training: an untrained bank with models up to 4 robots.
BANK4 = ModelBank(BankConfig(gcn_hidden_dim=16, gru_hidden_dim=16, horizon_frames=2,
                             window_s=1.0, frames=3, n_max=4, cnn_hidden_dim=8))
EP = make_episode(seed=3, robots=4, frames=40, humans=1)


def _play(drop: float, seed: int) -> tuple[Tally, dict]:
    tally, logs = Tally(), {r: [] for r in EP.robots}
    run_episode(BANK4, EP, drop, loss_rng(seed, 0, drop), tally, logs)
    return tally, logs


def test_no_loss_uses_every_seeing_robot():
    _, logs = _play(0.0, 1)
    seen = EP.human_seen()[:, :, 0]  # (R, T)
    assert seen.all(axis=0).any(), "the synthetic episode should have all four see the worker"
    checked = 0
    for lines in logs.values():
        for x in lines:
            k = int(seen[:, x["frame"]].sum())
            assert x["n"] == k  # every vote arrived
            if x["seen"]:
                assert x["mode"] == mode_name(k, 4)
                checked += k == 4
    assert checked > 0  # collective-4 whenever all four see the worker


def test_drops_are_seeded_and_change_modes():
    a, la = _play(0.3, 1)
    b, lb = _play(0.3, 1)
    c, _ = _play(0.3, 2)
    assert a.samples == b.samples and a.hits == b.hits and la == lb
    assert a.samples != c.samples
    full, _ = _play(0.0, 1)
    assert a.samples["collective-4"] < full.samples["collective-4"]
    assert a.samples["gnn"] == full.samples["gnn"]  # loss never changes what a robot sees
    modes = np.array([x["mode"] is not None for x in la["r1"]])
    assert modes.any()
