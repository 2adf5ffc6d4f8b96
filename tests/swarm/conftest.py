"""Shared fixtures: small synthetic episodes and a tiny trained model bank."""

from __future__ import annotations

import pytest
import torch

from swarm.config import BankConfig
from swarm.train import TrainConfig, train_bank
from tests.swarm.synth import make_episode

torch.set_num_threads(2)

TINY = BankConfig(gcn_hidden_dim=16, embed_dim=128, gru_hidden_dim=16, horizon_frames=3,
                  window_s=1.0, frames=5, n_max=3, cnn_hidden_dim=8)


@pytest.fixture(scope="session")
def episodes():
    """Four train, one val, one test episode: 3 robots, 2 humans, 60 frames."""
    eps = [make_episode(seed=s, robots=3, frames=60, humans=2) for s in range(6)]
    return {"train": eps[:4], "val": eps[4:5], "test": eps[5:]}


@pytest.fixture(scope="session")
def tiny_bank(episodes):
    cfg = TrainConfig(seed=0, gcn_epochs=2, gru_epochs=2, cnn_epochs=1, patience_epochs=2,
                      max_steps_per_epoch=5, progress=False)
    return train_bank(episodes["train"], episodes["val"], TINY, cfg, meta={"data": "synthetic"})
