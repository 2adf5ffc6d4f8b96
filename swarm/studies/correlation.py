"""``correlation``: Spearman's rho of visibility and of confidence against accuracy.

The paper pairs a robot's visibility ratio and its prediction confidence with its prediction
accuracy "across varying scenarios" and reports rho with p < .04, which a per-frame pairing
(thousands of 0/1 accuracies) would not give; we take as unit one robot in one episode: the
mean visibility ratio and the mean confidence of its votes, against the accuracy of those votes
(its active model at frame t, ``vote_t``). Units with fewer than ``MIN_VOTES`` votes are left
out (their accuracy is mostly noise). Shipped bank, 4 robots, scenarios 1-3 by default.
"""

from __future__ import annotations

import numpy as np
from tqdm import tqdm

from swarm import paper
from swarm.evaluate import EpisodePredictions, predict_episode
from swarm.studies.context import StudyContext, StudyResult
from swarm.studies.metrics import spearman
from swarm.studies.tables import clean, markdown_table

MIN_VOTES = 10
DEFAULT_SCENARIOS = (1, 2, 3)


def units(pred: EpisodePredictions) -> list[tuple[float, float, float]]:
    """(mean visibility, mean confidence, accuracy) per robot with >= MIN_VOTES votes."""
    out = []
    for r in range(pred.seen.shape[0]):
        m = pred.seen[r] & (pred.vote[r] >= 0)
        n = int(m.sum())
        if n < MIN_VOTES:
            continue
        acc = float(np.mean(pred.vote[r][m] == pred.label[m]))
        out.append((float(pred.vis[r][m].mean()), float(pred.conf[r][m].mean()), acc))
    return out


def run(ctx: StudyContext) -> StudyResult:
    bank = ctx.bank()
    rows: list[tuple[float, float, float]] = []
    scenarios = tuple(ctx.option("scenarios", DEFAULT_SCENARIOS))
    for s in scenarios:
        for ep in tqdm(ctx.eval_episodes(s, 4), desc=f"correlation s{s}",
                       disable=not ctx.progress):
            rows += units(predict_episode(bank, ep))
    if len(rows) < 3:
        raise ValueError(f"correlation needs at least 3 (episode, robot) units, got {len(rows)}")
    vis, conf, acc = (np.array(c) for c in zip(*rows, strict=True))
    rv, pv = spearman(vis, acc)
    rc, pc = spearman(conf, acc)
    payload = clean({"visibility": {"rho": rv, "p": pv}, "confidence": {"rho": rc, "p": pc},
                     "units": len(rows), "unit": "robot x episode", "min_votes": MIN_VOTES,
                     "scenarios": list(scenarios), "episodes": ctx.episodes, "seed": ctx.seed})
    md = (f"Spearman's rho against accuracy, unit = one robot in one episode ({len(rows)} units, "
          f"scenarios {list(scenarios)}, {ctx.episodes} episodes each); ours (paper's)\n\n"
          + markdown_table(["Against accuracy", "rho", "p"], [
              ["visibility", f"{rv:.3f} ({paper.CORRELATION['visibility']})", f"{pv:.2g} (<.04)"],
              ["confidence", f"{rc:.3f} ({paper.CORRELATION['confidence']})", f"{pc:.2g} (<.04)"],
          ]))
    return StudyResult("correlation", payload, md)
