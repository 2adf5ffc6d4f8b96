"""A study context on synthetic episodes, with on-demand training replaced by untrained banks."""

from __future__ import annotations

import zlib
from collections.abc import Callable

import pytest

from swarm.bundle import ModelBank
from swarm.studies import cache
from swarm.studies.context import StudyContext
from tests.swarm.synth import make_episode


def synthetic_source(calls: list[dict] | None = None) -> Callable[..., list]:
    def source(*, scenario: int, robots: int, humans: int, episodes: int, seed: int,
               purpose: str, desc: str) -> list:
        if calls is not None:
            calls.append({"scenario": scenario, "robots": robots, "purpose": purpose})
        base = zlib.crc32(f"{seed}-{scenario}-{purpose}".encode())
        return [make_episode(seed=base + i, robots=robots, frames=50, humans=humans,
                             scenario=scenario) for i in range(episodes)]

    return source


@pytest.fixture
def ctx(tmp_path, tiny_bank) -> StudyContext:
    c = StudyContext(source=synthetic_source(), seed=5, episodes=1, out=tmp_path / "fig",
                     cache_dir=tmp_path / "cache", progress=False)
    c._bank = tiny_bank
    return c


@pytest.fixture
def fast_training(monkeypatch) -> list[str]:
    """On-demand training returns an untrained bank of the asked config (shapes only)."""
    trained: list[str] = []

    def fake(train, val, config, tcfg, meta):
        trained.append(meta["variant"])
        return ModelBank(config, meta=meta)

    monkeypatch.setattr(cache, "train_bank", fake)
    return trained
