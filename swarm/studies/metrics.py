"""Accuracy bookkeeping shared by the studies: per-robot restriction, pooling, confusion, rho."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import replace

import numpy as np

from swarm.classes import NUM_ACTIONS
from swarm.evaluate import METRICS, EpisodePredictions, summarize


def only_robot(p: EpisodePredictions, r: int) -> EpisodePredictions:
    """``p`` with robot ``r``'s robot-frames only (the consensus, shared by all, is kept)."""
    keep = np.zeros(p.seen.shape[0], bool)
    keep[r] = True
    return replace(p, seen=p.seen & keep[:, None, None])


def only_human(p: EpisodePredictions, h: int) -> EpisodePredictions:
    """``p`` with human ``h``'s robot-frames and consensus only."""
    keep = np.zeros(p.seen.shape[2], bool)
    keep[h] = True
    cons = np.where(keep[None, :], p.consensus, -1)
    return replace(p, seen=p.seen & keep[None, None, :], consensus=cons)


def pooled(preds: Iterable[EpisodePredictions]) -> dict[str, float]:
    """Pooled accuracy per metric of :mod:`swarm.evaluate` (NaN where no sample)."""
    acc = summarize(list(preds))
    return {m: float(acc[m]) for m in METRICS}


def confusion(preds: Sequence[EpisodePredictions], which: str) -> np.ndarray:
    """(4, 4) counts, rows the true action, columns the predicted one, at frame t.

    ``which``: "ego" (every robot-frame that sees the human) or "collective" (those where the
    collective mode is active).
    """
    m = np.zeros((NUM_ACTIONS, NUM_ACTIONS), np.int64)
    for p in preds:
        y = np.broadcast_to(p.label[None], p.seen.shape)
        if which == "ego":
            pred, mask = p.ego[..., 0], p.seen
        elif which == "collective":
            pred, mask = p.collective[..., 0], p.seen & (p.n_robots >= 2)
        else:
            raise ValueError(f"confusion of 'ego' or 'collective', not {which!r}")
        np.add.at(m, (y[mask], pred[mask]), 1)
    return m


def spearman(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Spearman's rho and its two-sided p-value (scipy.stats.spearmanr; average ranks on ties).

    NaN, NaN when fewer than 3 pairs or either side is constant (rho is undefined then).
    """
    from scipy.stats import spearmanr

    xa, ya = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if xa.shape != ya.shape or xa.ndim != 1:
        raise ValueError(f"spearman needs two equal-length 1-D sequences, got {xa.shape}, "
                         f"{ya.shape}")
    if len(xa) < 3 or np.ptp(xa) == 0 or np.ptp(ya) == 0:
        return float("nan"), float("nan")
    res = spearmanr(xa, ya)
    return float(res.statistic), float(res.pvalue)
