import pickle

import pytest
import torch

from swarm.bundle import BankError, ModelBank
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


def test_arbitrary_pickles_are_refused(tmp_path, capsys):
    path = tmp_path / "evil.pt"
    torch.save({"format": 1, "payload": Evil()}, path)
    with pytest.raises(BankError, match="refused, never run") as info:
        ModelBank.load(path)
    assert isinstance(info.value.__cause__, pickle.UnpicklingError)
    assert "pwned" not in capsys.readouterr().out


@pytest.mark.parametrize("content", [b"", b"random bytes, not a torch file", None])
def test_files_that_are_no_bank_raise_a_bank_error_naming_them(tmp_path, content):
    path = tmp_path / "x.pt"
    if content is None:
        torch.save({"format": 1, "meta": {}}, path)  # a dict without its keys
    else:
        path.write_bytes(content)
    with pytest.raises(BankError, match=r"x\.pt"):
        ModelBank.load(path)


def test_config_validation():
    with pytest.raises(ValueError):
        BankConfig(feat_dim=12)
    with pytest.raises(ValueError):
        BankConfig(n_max=1)
    with pytest.raises(ValueError):
        BankConfig(gru_dropout=1.5)
