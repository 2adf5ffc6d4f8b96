"""Fixtures of the fleet tests: fleets made by the real tool in temporary folders."""

from __future__ import annotations

from pathlib import Path

import pytest

from peer.fleet.store import FleetSpec, init_fleet


@pytest.fixture
def fleet_dir(tmp_path: Path) -> Path:
    root = tmp_path / "fleet"
    init_fleet(root, ["r1", "r2", "r3", "r4"], FleetSpec())
    return root


@pytest.fixture
def other_fleet_dir(tmp_path: Path) -> Path:
    """A fleet of another CA with the same member names."""
    root = tmp_path / "other"
    init_fleet(root, ["r1", "r2", "r3"], FleetSpec())
    return root


# The small random model bank of the peer tests: a real `swarm peer` without training.
from tests.peer.conftest import bank_path  # noqa: E402, F401
