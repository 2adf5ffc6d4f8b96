"""A robot peer runs without torch: its bank is the .npz arrays, its forward passes NumPy."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from peer.launch import Child, child_env, loop_endpoint

pytestmark = pytest.mark.timeout(120)
ROOT = Path(__file__).resolve().parents[2]


def test_swarm_peer_never_imports_torch(tmp_path):
    """The real ``swarm peer`` process, up to its liveliness token and the start event
    (bank loaded, perception built), imports no torch module (``-X importtime`` lists every
    module a process imports, on stderr)."""
    env = child_env(ROOT)
    argv = [sys.executable, "-X", "importtime", "-m", "swarm_cli.main", "peer", "--robot", "r1",
            "--log-json", "--no-multicast-scouting", "--listen", loop_endpoint(0)]
    child = Child("r1", argv, None, tmp_path, env)
    try:
        start = child.wait_event("start", 60)
        assert start is not None, child.stderr_tail()
        assert start["models"]["weights"] == "default.npz"
    finally:
        assert child.stop() == 0, child.stderr_tail()
    imported = [ln.rsplit("|", 1)[-1].strip() for ln in child.err_path.read_text().splitlines()
                if ln.startswith("import time:")]
    assert "peer.engine" in imported  # the listing is real: the peer's own modules are in it
    assert not [m for m in imported if m == "torch" or m.startswith("torch.")]


def test_runtime_bank_picks_the_reader_by_suffix(tmp_path):
    import torch

    from peer.perception import load_runtime_bank
    from swarm.bank_arrays import ArrayBank
    from swarm.bundle import ModelBank

    torch.manual_seed(0)
    tiny_bank = ModelBank()
    tiny_bank.to_arrays().save(tmp_path / "b.npz")
    tiny_bank.save(tmp_path / "b.pt")
    assert isinstance(load_runtime_bank(tmp_path / "b.npz"), ArrayBank)
    assert not isinstance(load_runtime_bank(tmp_path / "b.pt"), ArrayBank)
