"""How far a perfect view takes the prediction: a GRU on the worker's TRUE state.

``swarm eval ceiling``. The bank's models see a worker through detections: boxes, keypoints,
estimated floor positions. This study removes perception: the simulator steps its workers alone
(no robots, no cameras; ``sim_bridge.true_state``, the same walks as the episodes of the same
seeds) and hands in their true state every frame as :class:`Track` s (a :class:`TrackSource`,
so that ``swarm`` does not import the simulator); the study trains a GRU of the bank's size on
windows of that state, the same window as the bank's (2 s, 10 frames by default), to predict
the frame's label. It is scored on every frame of fresh test episodes.

What the GRU may see comes in blocks, added one at a time (``FEATURE_SETS``):

=========  ====  ============================================================================
block      dims  value per frame
=========  ====  ============================================================================
position   6     floor position / 10 m, distance to each station's work spot / 10 m
heading    4     cos, sin of the body's yaw and of the head's yaw (world frame)
motion     2     speed m/s, on the way (not dwelling at a station)
posture    6     one-hot of the skeleton's posture (stand, walk, sit, bend, reach, reach high)
=========  ====  ============================================================================

The accuracy with every block is what a model with this window could reach if perception were
perfect, on this layout and scenario, with this much training data; the gap to the bank's
collective model is what perception costs. A learned model, so the figure grows with the
training episodes: run several sizes (``train_episodes``) to see how far data alone goes.

A learned model also varies with its initial weights and batch order: on 40 episodes one GRU
scored up to 3.3 points above another of the same data (docs/studies.md). ``repeats`` trains each
(feature set, size) that many times, from seeds derived per repeat, and reports the mean with
the smallest and largest; the first repeat's seed is the one a single run uses.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch
import torch.nn.functional as F

from swarm.nn.temporal import WindowGRU
from swarm.seeds import check_disjoint, episode_seeds, repeat_seed
from swarm.training_loop import FitConfig, fit
from swarm.window import WindowConfig

log = logging.getLogger(__name__)

FEATURE_SETS: tuple[tuple[str, ...], ...] = (
    ("position",),
    ("position", "heading"),
    ("position", "heading", "motion"),
    ("position", "heading", "motion", "posture"),
)
BLOCKS = FEATURE_SETS[-1]


@dataclass(frozen=True)
class CeilingConfig:
    scenario: int = 3
    humans: int = 1
    seconds: float = 60.0
    # Training sizes to report, episodes each (15 % of each held out for early stopping).
    train_episodes: tuple[int, ...] = (40,)
    test_episodes: int = 30
    train_seed: int = 0
    test_seed: int = 1000
    window: WindowConfig = field(default_factory=WindowConfig)
    # Which blocks each reported GRU sees, one GRU per entry.
    feature_sets: tuple[tuple[str, ...], ...] = FEATURE_SETS
    hidden_dim: int = 128
    # Longer than the bank's caps: small training sets take many short epochs to converge, and
    # a ceiling should not be an undertrained model's.
    epochs: int = 30
    patience_epochs: int = 5
    batch_windows: int = 512
    lr: float = 3e-3
    # Same cap per epoch as the bank's training (swarm.train.TrainConfig).
    max_steps_per_epoch: int = 200
    # GRUs per (feature set, size), each from its own initial weights and batch order; the
    # reported accuracy is their mean, because a single small-data run is a draw, not a ceiling.
    repeats: int = 1
    progress: bool = False

    def __post_init__(self) -> None:
        if not self.train_episodes or min(self.train_episodes) < 2:
            raise ValueError("train_episodes: sizes of at least 2 episodes")
        if self.test_episodes < 1 or self.seconds <= 0 or self.humans < 1 or self.repeats < 1:
            raise ValueError("test_episodes, seconds, humans and repeats must be positive")
        if self.train_seed == self.test_seed:
            raise ValueError("training and test episodes must come from different seeds")
        unknown = {b for fs in self.feature_sets for b in fs} - set(BLOCKS)
        if not self.feature_sets or not all(self.feature_sets) or unknown:
            raise ValueError(f"feature_sets: non-empty sets of blocks {BLOCKS}, "
                             f"unknown {sorted(unknown)}")


@dataclass
class Track:
    """One worker through one episode: (T, D) blocks of true state and (T,) labels."""

    blocks: dict[str, np.ndarray]
    labels: np.ndarray

    def features(self, names: Sequence[str]) -> np.ndarray:
        return np.concatenate([self.blocks[n] for n in names], axis=1)


class TrackSource(Protocol):
    """Every worker of the episode ``seed`` of ``scenario`` with ``humans`` workers, ``seconds``
    long, as true-state tracks (``sim_bridge.true_state.record``)."""

    def __call__(self, scenario: int, humans: int, seed: int, seconds: float
                 ) -> list[Track]: ...


# (N, F, D) window inputs and (N,) labels of one split.
Split = tuple[torch.Tensor, torch.Tensor]


def windows(tracks: Sequence[Track], names: Sequence[str], window: WindowConfig) -> Split:
    """One window per frame of every track: (N, F, D) inputs (zeros before the start), (N,)."""
    xs, ys = [], []
    off = window.offsets
    for tr in tracks:
        x = tr.features(names)
        idx = np.arange(len(x))[:, None] + off[None, :]                     # (T, F)
        w = np.where((idx >= 0)[..., None], x[np.clip(idx, 0, None)], 0.0)   # (T, F, D)
        xs.append(w)
        ys.append(tr.labels)
    return (torch.from_numpy(np.concatenate(xs).astype(np.float32)),
            torch.from_numpy(np.concatenate(ys)))


def train_and_score(train: Sequence[Track], val: Sequence[Track], test: Sequence[Track],
                    names: Sequence[str], cfg: CeilingConfig, seeds: Sequence[int]
                    ) -> list[dict[str, float]]:
    """One GRU per seed on ``names`` of ``train`` (early stopping on ``val``); frame-t accuracy
    of each on ``test``. The windows are built once for all of them."""
    splits = [windows(tracks, names, cfg.window) for tracks in (train, val, test)]
    return [_fit_gru(*splits, desc="+".join(names), cfg=cfg, seed=seed) for seed in seeds]



def _fit_gru(train: Split, val: Split, test: Split, desc: str, cfg: CeilingConfig,
             seed: int) -> dict[str, float]:
    t0 = time.perf_counter()
    (xtr, ytr), (xte, yte) = train, test
    torch.manual_seed(seed)
    model = WindowGRU(xtr.shape[-1], cfg.hidden_dim, horizon_frames=0)

    def loss_fn(idx: np.ndarray, rng: np.random.Generator) -> torch.Tensor:
        i = torch.from_numpy(idx)
        return F.cross_entropy(model(xtr[i])[:, 0], ytr[i])

    def accuracy(x: torch.Tensor, y: torch.Tensor) -> float:
        with torch.no_grad():
            pred = torch.cat([model(x[i:i + 4096])[:, 0].argmax(-1)
                              for i in range(0, len(x), 4096)])
        return float((pred == y).float().mean())

    fit_cfg = FitConfig(epochs=cfg.epochs, batch_size=cfg.batch_windows, lr=cfg.lr,
                        patience_epochs=cfg.patience_epochs,
                        max_steps_per_epoch=cfg.max_steps_per_epoch, progress=cfg.progress,
                        desc=desc)
    report = fit(model, len(ytr), loss_fn, lambda: accuracy(*val), fit_cfg,
                 np.random.default_rng(seed))
    return {"accuracy": accuracy(xte, yte), "val_accuracy": report.best_score,
            "epochs": report.epochs, "train_windows": len(ytr), "test_windows": len(yte),
            "seconds": time.perf_counter() - t0}


def run_ceiling(cfg: CeilingConfig, record: TrackSource) -> list[dict[str, object]]:
    """Rows of (feature set, training episodes, test accuracy), feature sets x sizes.

    ``accuracy`` is the mean over ``cfg.repeats`` GRUs, ``accuracies`` each one's,
    ``accuracy_min`` / ``accuracy_max`` their range and ``epochs`` each one's epoch count.
    """
    t0 = time.perf_counter()
    biggest = max(cfg.train_episodes)
    train_seeds = episode_seeds(cfg.train_seed, biggest)
    test_seeds = episode_seeds(cfg.test_seed, cfg.test_episodes)
    check_disjoint(train_seeds, test_seeds, "swarm eval ceiling")
    pool = [record(cfg.scenario, cfg.humans, s, cfg.seconds) for s in train_seeds]
    test = [t for s in test_seeds for t in record(cfg.scenario, cfg.humans, s, cfg.seconds)]
    log.info("recorded %d + %d episodes of true state in %.0f s", biggest, cfg.test_episodes,
             time.perf_counter() - t0)
    rows: list[dict[str, object]] = []
    for size in sorted(cfg.train_episodes):
        n_val = max(1, round(0.15 * size))
        train = [t for ep in pool[:size - n_val] for t in ep]
        val = [t for ep in pool[size - n_val:size] for t in ep]
        for k, names in enumerate(cfg.feature_sets):
            seeds = [repeat_seed(cfg.train_seed, size, k, rep) for rep in range(cfg.repeats)]
            runs = train_and_score(train, val, test, names, cfg, seeds)
            for rep, res in enumerate(runs):
                log.info("ceiling %s, %d episodes, repeat %d: %.4f (%.0f s)", "+".join(names),
                         size, rep, res["accuracy"], res["seconds"])
            accs = [float(r["accuracy"]) for r in runs]
            rows.append({"features": "+".join(names), "train_episodes": size,
                         "accuracy": float(np.mean(accs)), "accuracies": accs,
                         "accuracy_min": min(accs), "accuracy_max": max(accs),
                         "val_accuracy": float(np.mean([r["val_accuracy"] for r in runs])),
                         "epochs": [r["epochs"] for r in runs],
                         "train_windows": runs[0]["train_windows"],
                         "test_windows": runs[0]["test_windows"]})
    return rows
