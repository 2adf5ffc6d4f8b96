r"""How well could anything that knows only *where* the workers are keep their names?

Scoring only (it reads the true positions): the bound that ``swarm eval association`` prints
beside its IDF1 for workers dressed alike, so that a figure can be read against what the
world allows (docs/association.md, "What position can carry").

The ideal position-only tracker knows every worker's exact floor position in every frame,
seen or not. It can tell two workers apart except where they have stood within
``resolution_m`` of each other for at least ``min_together_s`` (or from the first frame:
workers who start together): when they part, nothing in their positions says who is who,
so it names them by a coin flip. Its expected IDF1, over every worker-frame of an episode,
is

.. math::
    \mathrm{IDF1} = \mathbb{E}_{\text{flips}} \left[ \max_{\pi} \frac{1}{TH}
    \sum_{t, w} [\,\ell_t(w) = \pi(w)\,] \right],

with :math:`\ell_t(w)` the name the tracker gives worker :math:`w` at frame :math:`t` (the
names exchanged at every flip) and :math:`\pi` IDF1's best one-to-one matching of names to
workers. The expectation is over ``draws`` seeded flips. A resolution is what the
measurements allow: a camera's floor placement is off by 0.2-0.5 m along the viewing ray,
so 0.5 m is about what single views give and 0.2 m what perfect multi-view fusion would.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from sim_bridge.humans import DT_S

# (frame at which the two part, worker index a, worker index b)
Parting = tuple[int, int, int]


def partings(xy: np.ndarray, resolution_m: float, min_together_frames: int) -> list[Parting]:
    """Where two workers part after standing together: ``xy`` (T, H, 2) true positions.

    A run of frames with the pair closer than ``resolution_m`` counts if it lasts at least
    ``min_together_frames`` or starts at frame 0; it parts at the run's first frame apart
    (a run lasting to the end never parts). Sorted by frame.
    """
    if xy.ndim != 3 or xy.shape[2] != 2:
        raise ValueError(f"xy must be (frames, workers, 2), got {xy.shape}")
    if resolution_m <= 0 or min_together_frames < 1:
        raise ValueError("resolution_m must be > 0 and min_together_frames >= 1")
    frames = xy.shape[0]
    out: list[Parting] = []
    for a, b in itertools.combinations(range(xy.shape[1]), 2):
        close = np.linalg.norm(xy[:, a] - xy[:, b], axis=1) < resolution_m
        # Run starts and ends from the edges of the padded boolean series.
        edges = np.diff(np.concatenate([[0], close.astype(np.int8), [0]]))
        for start, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1),
                              strict=True):
            if end < frames and (end - start >= min_together_frames or start == 0):
                out.append((int(end), a, b))
    return sorted(out)


def coin_flip_idf1(frames: int, workers: int, events: Sequence[Parting], draws: int,
                   rng: np.random.Generator) -> float:
    """Expected IDF1 over every worker-frame when each parting swaps the two names with
    probability 1/2 (``draws`` samples of the flips)."""
    if frames < 1 or workers < 1 or draws < 1:
        raise ValueError("frames, workers and draws must be >= 1")
    cuts = sorted({f for f, _, _ in events})
    bounds = [0, *cuts, frames]
    seg_len = np.diff(bounds)  # (segments,)
    perms = list(itertools.permutations(range(workers)))
    total = 0.0
    for _ in range(draws):
        names = list(range(workers))
        seg_names = []
        e = 0
        for f in bounds[:-1]:
            while e < len(events) and events[e][0] == f:
                _, a, b = events[e]
                if rng.random() < 0.5:
                    names[a], names[b] = names[b], names[a]
                e += 1
            seg_names.append(tuple(names))
        labels = np.asarray(seg_names)  # (segments, workers): the name each worker carries
        best = max(int(seg_len @ (labels == np.asarray(p)).sum(axis=1)) for p in perms)
        total += best / (frames * workers)
    return total / draws


def position_ceiling(trajectories: Sequence[np.ndarray], resolutions_m: Sequence[float],
                     dt_s: float = DT_S, min_together_s: float = 0.5, draws: int = 256,
                     seed: int = 0) -> dict[str, float]:
    """The ideal tracker's IDF1 over several episodes (each (T, H, 2)), pooled by
    worker-frames, per resolution: {"0.2": idf1, ...}."""
    min_frames = max(1, round(min_together_s / dt_s))
    out: dict[str, float] = {}
    for res in resolutions_m:
        rng = np.random.default_rng(seed)
        hits = cells = 0.0
        for xy in trajectories:
            frames, workers = xy.shape[0], xy.shape[1]
            ev = partings(xy, float(res), min_frames)
            hits += coin_flip_idf1(frames, workers, ev, draws, rng) * frames * workers
            cells += frames * workers
        out[f"{float(res):g}"] = hits / cells if cells else float("nan")
    return out

