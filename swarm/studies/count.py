"""``count``: accuracy against the number of robots, 1 to 6, on scenario 3.

One bank with collective models up to n = 6, trained on demand on 6-robot episodes (cached).
Each count k uses the first k robots of the same fresh 6-robot episodes, so every count sees
the same worker trajectories. With one robot there is no collective mode (collective_t "-"),
and the consensus is that robot's ego vote.

Every count is scored on the same (frame, worker) pairs, so that the rows compare:

- ``consensus``: over all pairs of the episodes; a pair that none of the k robots sees has no
  decision and counts as wrong (a robot that lost the worker from view cannot tell where they
  are heading; seeing more of the hall is what more robots are for);
- ``consensus_r1``: over the pairs that r1, the robot of k = 1, sees: what the others add to
  the decision where the single robot has one (equal coverage);
- ``coverage``: share of pairs that some robot sees; ``consensus_decided``: accuracy over the
  covered pairs only (a different set for every k, the easiest one for k = 1).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from tqdm import tqdm

from swarm.config import BankConfig
from swarm.evaluate import EpisodePredictions, predict_episode
from swarm.studies.cache import Variant, get_bank
from swarm.studies.context import StudyContext, StudyResult
from swarm.studies.episodes import first_robots
from swarm.studies.metrics import pooled
from swarm.studies.tables import clean, paired_table

SCENARIO = 3
MAX_ROBOTS = 6
COLUMNS = [("Ego t", "ego_t"), ("Coll. t", "collective_t"),
           ("Consensus, all frames", "consensus"), ("Consensus, r1's frames", "consensus_r1"),
           ("Covered", "coverage"), ("Consensus, covered frames", "consensus_decided")]


def fixed_frame_scores(preds: Sequence[EpisodePredictions]) -> dict[str, float]:
    """``consensus`` over all (frame, worker) pairs, ``consensus_r1`` over the pairs robot 0
    sees, and ``coverage`` (see the module docstring)."""
    n = sum(p.label.size for p in preds)
    covered = sum(int(np.sum(p.consensus >= 0)) for p in preds)
    right = sum(int(np.sum(p.consensus == p.label)) for p in preds)
    n_r1 = sum(int(np.sum(p.seen[0])) for p in preds)
    right_r1 = sum(int(np.sum((p.consensus == p.label) & p.seen[0])) for p in preds)

    def ratio(a: int, b: int) -> float:
        return a / b if b else float("nan")

    return {"consensus": ratio(right, n), "consensus_r1": ratio(right_r1, n_r1),
            "coverage": ratio(covered, n)}


def variant(max_robots: int = MAX_ROBOTS) -> Variant:
    return Variant(f"count-n{max_robots}", BankConfig(n_max=max_robots), robots=max_robots)


def run(ctx: StudyContext) -> StudyResult:
    max_r = int(ctx.option("max_robots", MAX_ROBOTS))
    v = variant(max_r)
    bank = get_bank(ctx, v)
    eps = ctx.eval_episodes(SCENARIO, max_r)
    rows = []
    for k in tqdm(range(1, max_r + 1), desc="count: robots", disable=not ctx.progress):
        preds = [predict_episode(bank, first_robots(ep, k)) for ep in eps]
        acc = pooled(preds)  # its consensus is over the covered pairs
        acc = {**acc, "consensus_decided": acc["consensus"], **fixed_frame_scores(preds)}
        rows.append({"robots": k, **{f: acc[f] for _, f in COLUMNS}})
    rows = clean(rows)
    md = (f"Scenario {SCENARIO}, first k of {max_r} robots, {len(eps)} episodes, bank "
          f"`{v.name}` (trained on demand, cache key {v.key(ctx)}); accuracy %. The paper "
          "shows this as a figure only (gains flatten at the 4th robot).\n\n"
          + paired_table("Robots", rows, "robots", COLUMNS))
    figures = []
    if ctx.out is not None:
        from swarm.studies.figures import plot_sweep

        figures.append(plot_sweep(rows, "robots", COLUMNS, ctx.out / "accuracy_vs_robots.png",
                                  "robots", f"scenario {SCENARIO}, {len(eps)} episodes"))
    payload = {"rows": rows, "scenario": SCENARIO, "episodes": len(eps), "seed": ctx.seed,
               "bank": str(v.path(ctx)), "train": ctx.train.as_dict()}
    return StudyResult("count", payload, md, figures)
