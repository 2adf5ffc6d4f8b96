"""What every study gets: the bank, a source of fresh episodes, the cache, the options.

Episodes come from an :class:`EpisodeSource` that the caller provides (the CLI wraps
``sim_bridge``; tests pass synthetic episodes), so that ``swarm`` keeps not importing the
simulator. Evaluation episodes are requested with purpose ``"eval"`` and the study seed,
training episodes of on-demand banks with purpose ``"train"`` and the training seed: the
source derives disjoint simulator seeds from (seed, scenario, purpose).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

from swarm.bundle import ModelBank
from swarm.data.episode import Episode

log = logging.getLogger(__name__)


class EpisodeSource(Protocol):
    """Episodes of one setting. Prefix-stable: the first n of a request for m >= n episodes
    are the n of a request for n (sim_bridge's per-episode seeds are spawned that way)."""

    def __call__(self, *, scenario: int, robots: int, humans: int, episodes: int, seed: int,
                 purpose: str, desc: str) -> list[Episode]: ...


@dataclass(frozen=True)
class EpisodeRequest:
    scenario: int
    robots: int
    humans: int
    episodes: int
    seed: int
    purpose: str = "eval"

    def __post_init__(self) -> None:
        if self.purpose not in ("eval", "train"):
            raise ValueError(f"purpose must be 'eval' or 'train', got {self.purpose!r}")
        if self.episodes < 1 or self.robots < 1 or self.humans < 1:
            raise ValueError("episodes, robots and humans must be >= 1")


@dataclass(frozen=True)
class TrainBudget:
    """How on-demand banks are trained (reduced so that ``swarm eval all`` fits on 2 cores)."""

    episodes: int = 20          # training episodes per scenario (the last 20 % validate)
    scenarios: tuple[int, ...] = (3,)
    # Wall-clock cap of all training stages of one bank (None: none). Off by default: a time
    # cap gives a costlier variant (10 frames per window) fewer epochs than a cheap one (3),
    # and a result that depends on the machine's load; the epoch caps below bound the cost.
    budget_s: float | None = None
    seed: int = 0               # training seed (never the study's evaluation seed's episodes)
    gcn_epochs: int = 10
    gru_epochs: int = 5
    cnn_epochs: int = 4

    def __post_init__(self) -> None:
        if self.episodes < 2:
            raise ValueError("on-demand training needs at least 2 episodes per scenario")
        if self.budget_s is not None and self.budget_s <= 0:
            raise ValueError("budget_s must be positive")
        if min(self.gcn_epochs, self.gru_epochs, self.cnn_epochs) < 1:
            raise ValueError("epoch caps must be >= 1")

    def as_dict(self) -> dict[str, Any]:
        return {"episodes": self.episodes, "scenarios": list(self.scenarios),
                "budget_s": self.budget_s, "seed": self.seed, "gcn_epochs": self.gcn_epochs,
                "gru_epochs": self.gru_epochs, "cnn_epochs": self.cnn_epochs}


@dataclass
class StudyContext:
    source: EpisodeSource
    seed: int
    episodes: int
    bank_path: str | None = None          # None: the packaged default bank
    out: Path | None = None               # figures and logs go here when set
    cache_dir: Path = field(default_factory=lambda: Path.home() / ".cache" / "swarm")
    train: TrainBudget = field(default_factory=TrainBudget)
    progress: bool = True
    options: dict[str, Any] = field(default_factory=dict)
    # Version of the episode generator behind ``source`` (the CLI passes sim_bridge's
    # GENERATOR_VERSION): part of every cached bank's key, so new simulated data retrains.
    data_version: str = ""
    # What a study needs from the simulator beyond episodes, by name (the CLI wraps sim_bridge):
    # "noise_levels", the noise study's LevelSource (swarm.studies.noise).
    sources: dict[str, Any] = field(default_factory=dict)
    _episodes: dict[EpisodeRequest, list[Episode]] = field(default_factory=dict, repr=False)
    _bank: ModelBank | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ValueError("episodes must be >= 1")

    def bank(self) -> ModelBank:
        """The shipped (or --weights) bank, loaded once."""
        if self._bank is None:
            self._bank = ModelBank.load(self.bank_path)
        return self._bank

    def fetch(self, req: EpisodeRequest) -> list[Episode]:
        """Episodes for ``req``, generated once per run and shared between studies."""
        if req not in self._episodes:
            for have, eps in self._episodes.items():
                if have.episodes >= req.episodes and replace(have, episodes=req.episodes) == req:
                    return eps[:req.episodes]
            desc = f"{req.purpose} s{req.scenario} {req.robots}r {req.humans}h"
            self._episodes[req] = self.source(
                scenario=req.scenario, robots=req.robots, humans=req.humans,
                episodes=req.episodes, seed=req.seed, purpose=req.purpose, desc=desc)
        return self._episodes[req]

    def eval_episodes(self, scenario: int, robots: int = 4, humans: int = 1,
                      episodes: int | None = None) -> list[Episode]:
        return self.fetch(EpisodeRequest(scenario, robots, humans, episodes or self.episodes,
                                         self.seed, "eval"))

    def option(self, name: str, default: Any) -> Any:
        v = self.options.get(name)
        return default if v is None else v


@dataclass
class StudyResult:
    """A study's JSON payload, its markdown table(s) and the figures it drew."""

    name: str
    payload: dict[str, Any]
    markdown: str
    figures: list[Path] = field(default_factory=list)
    command: str = ""


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """Run a study's per-frame work of single robots on one torch thread (faster than two
    fighting for it), then restore the caller's setting."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)
