"""One supervised training loop (Adam, mini-batches, early stopping) shared by every stage."""

from __future__ import annotations

import copy
import logging
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FitConfig:
    epochs: int = 20
    batch_size: int = 256
    lr: float = 2e-3
    weight_decay: float = 1e-5
    # Stop when the validation score has not improved for this many epochs.
    patience_epochs: int = 4
    # Bounds the cost of an epoch on big data sets: an "epoch" is at most this many steps.
    max_steps_per_epoch: int | None = None
    # Wall-clock cap of the stage: the epoch that crosses it ends early and is validated.
    time_budget_s: float | None = None
    # Halve the learning rate after this many epochs without improvement (before stopping).
    lr_patience_epochs: int = 2
    grad_clip: float = 5.0
    progress: bool = True
    desc: str = "train"

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 1 or self.lr <= 0 or self.patience_epochs < 1:
            raise ValueError(f"invalid FitConfig {self}")


@dataclass
class FitReport:
    best_score: float = -math.inf
    best_epoch: int = -1
    epochs: int = 0
    seconds: float = 0.0
    history: list[dict[str, float]] = field(default_factory=list)


def fit(model: nn.Module, n_train: int,
        loss_fn: Callable[[np.ndarray, np.random.Generator], torch.Tensor],
        val_fn: Callable[[], float], cfg: FitConfig, rng: np.random.Generator,
        params: Iterable[nn.Parameter] | None = None) -> FitReport:
    """Train ``model`` on sample indices 0..n_train-1 and keep the best-validating weights.

    ``loss_fn(idx, rng)`` returns the mean loss of the samples ``idx``; ``val_fn()`` returns a
    score to maximise (accuracy). The model is left in eval mode with the best weights.
    """
    params = list(params) if params is not None else list(model.parameters())
    opt = torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    report = FitReport()
    best_state = copy.deepcopy(model.state_dict())
    since_best = 0
    t0 = time.perf_counter()
    steps = math.ceil(n_train / cfg.batch_size)
    if cfg.max_steps_per_epoch:
        steps = min(steps, cfg.max_steps_per_epoch)
    for epoch in range(cfg.epochs):
        model.train()
        perm = rng.permutation(n_train)
        total, count = 0.0, 0
        bar = tqdm(range(steps), desc=f"{cfg.desc} {epoch + 1}/{cfg.epochs}", leave=False,
                   disable=not cfg.progress, mininterval=1.0)
        out_of_time = False
        for s in bar:
            idx = perm[s * cfg.batch_size:(s + 1) * cfg.batch_size]
            if len(idx) == 0:
                break
            if cfg.time_budget_s is not None and time.perf_counter() - t0 > cfg.time_budget_s:
                out_of_time = True
                break
            loss = loss_fn(idx, rng)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if cfg.grad_clip:
                nn.utils.clip_grad_norm_(params, cfg.grad_clip)
            opt.step()
            total += float(loss.detach()) * len(idx)
            count += len(idx)
            if s % 20 == 0:
                bar.set_postfix(loss=f"{total / max(count, 1):.4f}")
        model.eval()
        score = float(val_fn())
        train_loss = total / max(count, 1)
        report.history.append({"epoch": epoch + 1, "loss": train_loss, "val": score})
        report.epochs = epoch + 1
        improved = score > report.best_score + 1e-4
        if improved:
            report.best_score, report.best_epoch = score, epoch + 1
            best_state = copy.deepcopy(model.state_dict())
            since_best = 0
        else:
            since_best += 1
            if since_best % cfg.lr_patience_epochs == 0:
                for g in opt.param_groups:
                    g["lr"] *= 0.5
        msg = (f"{cfg.desc} epoch {epoch + 1}: loss {train_loss:.4f} val {score:.4f}"
               f"{' *' if improved else ''}")
        if cfg.progress:
            tqdm.write(msg)
        log.info(msg)
        if since_best >= cfg.patience_epochs:
            break
        if out_of_time or (cfg.time_budget_s is not None
                           and time.perf_counter() - t0 > cfg.time_budget_s):
            log.info("%s: time budget %.0f s reached", cfg.desc, cfg.time_budget_s)
            break
    model.load_state_dict(best_state)
    model.eval()
    report.seconds = time.perf_counter() - t0
    return report
