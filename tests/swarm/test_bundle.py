import pickle

import pytest
import torch

from swarm.bundle import ModelBank
from swarm.config import BankConfig


class Evil:
    def __reduce__(self):
        return (print, ("pwned",))


def test_save_load_roundtrip(tmp_path, tiny_bank):
    path = tmp_path / "bank.pt"
    tiny_bank.save(path)
    loaded = ModelBank.load(path)
    assert loaded.config == tiny_bank.config
    assert loaded.meta["data"] == "synthetic"
    assert loaded.meta["seed"] == 0
    for (k, a), (_, b) in zip(tiny_bank.state_dict().items(), loaded.state_dict().items(),
                              strict=True):
        assert torch.equal(a, b), k
    assert sorted(loaded.collective) == ["2", "3"]


def test_arbitrary_pickles_are_refused(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save({"format": 1, "payload": Evil()}, path)
    with pytest.raises(pickle.UnpicklingError):
        ModelBank.load(path)


def test_config_validation():
    with pytest.raises(ValueError):
        BankConfig(feat_dim=12)
    with pytest.raises(ValueError):
        BankConfig(n_max=1)
    with pytest.raises(ValueError):
        BankConfig(gru_dropout=1.5)
