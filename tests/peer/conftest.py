"""Fixtures of the peer tests (real processes are in test_processes.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)


@pytest.fixture(scope="session")
def bank_path(tmp_path_factory) -> str:
    """A small model bank with seeded random weights: the tests do not depend on training."""
    import torch

    from swarm.bundle import ModelBank

    torch.manual_seed(0)
    bank = ModelBank(meta={"version": "test-random"})
    bank.eval()
    path = tmp_path_factory.mktemp("bank") / "test.pt"
    bank.save(path)
    return str(path)


@pytest.fixture(scope="session")
def log_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("proc-logs")
