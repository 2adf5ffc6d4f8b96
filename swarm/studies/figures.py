"""The studies' PNG figures, drawn with matplotlib's Agg backend (no display needed)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from swarm.classes import NUM_ACTIONS

CLOSE = (2, 3)  # the two close stations of scenario 3 (assembly, manufacturing)


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def plot_sweep(rows: Sequence[Mapping[str, Any]], x: str, series: Sequence[tuple[str, str]],
               path: Path, xlabel: str, title: str) -> Path:
    """Accuracy (%) of each (label, field) against ``x``; None points are left out."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 3.4))
    xs = [r[x] for r in rows]
    for label, key in series:
        pts = [(xv, 100 * r[key]) for xv, r in zip(xs, rows, strict=True)
               if r.get(key) is not None]
        if pts:
            ax.plot(*zip(*pts, strict=True), marker="o", label=label)
    ax.set_xticks(xs)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("accuracy (%)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_confusion(conf: Mapping[str, Sequence[Sequence[int]]], path: Path) -> Path:
    """Row-normalised confusion matrices, ego beside collective (the paper's Figure 4)."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(conf), figsize=(4.2 * len(conf), 3.8))
    for ax, (name, m) in zip(np.atleast_1d(axes), conf.items(), strict=True):
        a = np.asarray(m, np.float64)
        norm = a / np.maximum(a.sum(axis=1, keepdims=True), 1)
        ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
        for i in range(NUM_ACTIONS):
            for j in range(NUM_ACTIONS):
                bold = i in CLOSE and j in CLOSE
                ax.text(j, i, f"{100 * norm[i, j]:.1f}", ha="center", va="center",
                        fontsize=8, fontweight="bold" if bold else "normal",
                        color="white" if norm[i, j] > 0.5 else "black")
        ax.add_patch(plt.Rectangle((CLOSE[0] - 0.5, CLOSE[0] - 0.5), 2, 2, fill=False,
                                   edgecolor="red", lw=1.5))
        ax.set_xticks(range(NUM_ACTIONS))
        ax.set_yticks(range(NUM_ACTIONS))
        ax.set_xlabel("predicted station")
        ax.set_ylabel("true station")
        ax.set_title(f"{name}-GRU, frame t (%, row-normalised)", fontsize=9)
    return _save(fig, path)


def plot_timeline(tl: Any, path: Path, title: str = "", human: int | None = None,
                  robot: str | None = None) -> Path:
    """One robot's active model (top) and the robots behind its decision (bottom) per frame,
    for one worker (the first robot and worker of the logs by default), as the paper draws."""
    from swarm.studies.timeline import mode_level

    plt = _plt()
    humans = tl.humans()
    if not humans:
        raise ValueError("no decision lines to plot")
    h = humans[0] if human is None else human
    robot = robot or tl.robots()[0]
    pts = tl.series(robot, h)
    if not pts:
        raise ValueError(f"no decisions of robot {robot!r} for human {h}")
    fig, (top, bot) = plt.subplots(2, 1, figsize=(8, 4.6), sharex=True)
    fr = [p.frame for p in pts]
    lv = [mode_level(p.mode) for p in pts]
    top_level = max(1, *lv)
    top.step(fr, lv, where="post", lw=1)
    bot.step(fr, [p.n for p in pts], where="post", lw=1, color="tab:orange")
    ticks = list(range(top_level + 1))
    top.set_yticks(ticks)
    top.set_yticklabels(["none", "ego", *(f"coll-{n}" for n in ticks[2:])], fontsize=8)
    top.set_ylabel("active model")
    bot.set_ylabel("robots in decision")
    bot.set_xlabel("frame (10 Hz)")
    top.set_title(f"{title + ', ' if title else ''}robot {robot}, human {h}", fontsize=9)
    for ax in (top, bot):
        ax.grid(alpha=0.3)
    return _save(fig, path)
