"""Varied appearances for training: give each worker of an episode a random clothing colour.

The simulator dresses worker k in the k-th colour of a fixed palette, so 1-human training data
shows only the first colour (yellow), like the paper's single training worker. ``recolour``
replaces the mean RGB of every detection of each worker by one colour drawn uniformly from the
RGB cube per (episode, worker), plus the detector's per-detection jitter (sigma 0.05), so the
models learn that clothing colour says nothing about where a worker goes. Test workers keep the
simulator's palette colours, which training then never showed exactly.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from swarm.data.episode import Episode

COLOR_JITTER = 0.05  # what sim_bridge.detector adds per human detection


def recolour(ep: Episode, rng: np.random.Generator) -> Episode:
    colors = ep.det_color.copy()
    persons = ep.det_cls == 0
    names = []
    for h in ep.humans:
        sel = persons & (ep.det_track == h)
        base = rng.uniform(0.0, 1.0, 3)
        jitter = rng.normal(0.0, COLOR_JITTER, (int(sel.sum()), 3))
        colors[sel] = np.clip(base + jitter, 0.0, 1.0)
        names.append("rgb(" + ",".join(f"{c:.2f}" for c in base) + ")")
    return replace(ep, det_color=colors.astype(np.float32),
                   meta={**ep.meta, "human_colors": names, "recoloured": True})
