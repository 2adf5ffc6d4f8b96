"""Banks that a study needs beyond the shipped one, trained on demand and cached on disk.

A variant is a :class:`~swarm.config.BankConfig`, the training episodes (scenarios, robots,
appearance) and the :class:`~swarm.studies.context.TrainBudget`. Its key is a SHA-256 of all of
that as canonical JSON, so changing any of it trains a new bank; the file is
``<cache>/banks/<key>.pt``, written with ``ModelBank.save`` (plain containers only) and
read with ``ModelBank.load`` (``torch.load(weights_only=True)``: a file holding a pickled
object is refused, never executed). Training goes through the public API,
:func:`swarm.train.train_bank`, on episodes from the context's source (purpose "train").
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from swarm.bundle import BANK_FORMAT, ModelBank
from swarm.config import BankConfig
from swarm.data.episode import Episode
from swarm.seeds import augment_rng
from swarm.studies.context import EpisodeRequest, StudyContext
from swarm.train import TrainConfig, train_bank

log = logging.getLogger(__name__)

VAL_SHARE = 0.2


class CacheError(RuntimeError):
    """A cached bank exists but cannot be loaded safely (corrupt, pickled, wrong format)."""


@dataclass(frozen=True)
class Variant:
    name: str
    config: BankConfig
    robots: int = 4
    humans: int = 1
    # "recolour": every training episode's workers get a random clothing colour (appearance).
    augment: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def key(self, ctx: StudyContext) -> str:
        # The whole training recipe is in the key (not only the budget): a changed default
        # of swarm.train (say, how collective models start) must not serve a stale bank.
        recipe = {k: v for k, v in asdict(train_config(ctx)).items() if k != "progress"}
        blob = {"bank_format": BANK_FORMAT, "config": self.config.to_dict(),
                "robots": self.robots, "humans": self.humans, "augment": self.augment,
                "train": ctx.train.as_dict(), "recipe": recipe, "extra": self.extra,
                "data": ctx.data_version}
        raw = json.dumps(blob, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(raw.encode()).hexdigest()[:16]

    def path(self, ctx: StudyContext) -> Path:
        # Keyed by content only: two studies asking for the same bank share one file (the
        # window study's 2 s bank is the humans study's single-appearance bank).
        return ctx.cache_dir / "banks" / f"{self.key(ctx)}.pt"


def train_config(ctx: StudyContext) -> TrainConfig:
    """The training configuration of on-demand banks: swarm.train's defaults, capped by the
    context's budget."""
    b = ctx.train
    return TrainConfig(seed=b.seed, budget_s=b.budget_s, gcn_epochs=b.gcn_epochs,
                       gru_epochs=b.gru_epochs, cnn_epochs=b.cnn_epochs, progress=ctx.progress)


def load_cached(path: Path) -> ModelBank:
    try:
        return ModelBank.load(path)
    except Exception as exc:  # UnpicklingError, format or shape mismatch, truncated file
        raise CacheError(f"cached bank {path} cannot be loaded safely ({type(exc).__name__}: "
                         f"{exc}); delete it to retrain") from exc


def split_train_val(eps: list[Episode]) -> tuple[list[Episode], list[Episode]]:
    n_val = max(1, round(len(eps) * VAL_SHARE))
    return eps[:-n_val], eps[-n_val:]


def training_episodes(ctx: StudyContext, v: Variant) -> tuple[list[Episode], list[Episode]]:
    train, val = [], []
    for s in ctx.train.scenarios:
        eps = ctx.fetch(EpisodeRequest(s, v.robots, v.humans, ctx.train.episodes,
                                       ctx.train.seed, "train"))
        if v.augment == "recolour":
            from swarm.data.appearance import recolour

            rng = augment_rng(ctx.train.seed, s)
            eps = [recolour(ep, rng) for ep in eps]
        elif v.augment:
            raise ValueError(f"unknown augmentation {v.augment!r}")
        tr, va = split_train_val(eps)
        train += tr
        val += va
    return train, val


def get_bank(ctx: StudyContext, v: Variant,
             trainer: Callable[..., ModelBank] | None = None) -> ModelBank:
    """The cached bank of ``v``, trained first (by ``trainer``, default
    :func:`swarm.train.train_bank`) if it is not in the cache."""
    trainer = trainer or train_bank
    path = v.path(ctx)
    if path.exists():
        log.info("%s: cached bank %s", v.name, path)
        return load_cached(path)
    t0 = time.perf_counter()
    train, val = training_episodes(ctx, v)
    log.info("%s: training on %d episodes (%d val), %s -> %s", v.name, len(train), len(val),
             ctx.train.as_dict(), path)
    tcfg = train_config(ctx)
    meta = {"variant": v.name, "key": v.key(ctx), "train": ctx.train.as_dict(),
            "robots": v.robots, "humans": v.humans, "augment": v.augment}
    bank = trainer(train, val, v.config, tcfg, meta)
    bank.meta["total_s"] = round(time.perf_counter() - t0, 1)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    bank.save(tmp)
    tmp.replace(path)  # atomic: a crash mid-write never leaves a half bank under the key
    return bank
