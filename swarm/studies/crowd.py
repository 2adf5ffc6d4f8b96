"""``crowd``: more delivering robots than the largest collective model (n_max).

With n robots delivering and n > n_max, the runtime runs the collective-n_max model; this
study measures which peers should enter the mean of its peer-embedding input: ``all`` of
them (the mean over more robots), or the n_max - 1 ``best`` by visibility x confidence (what
the model saw in training: n_max - 1 peers). Eight robots of scenario 3 (the layout's six
and two by the coverage search, sim_bridge/placement.py), in-process peers as in the loss
study, at drop 0 and 0.3. Rows: per rule and drop, the accuracy of the collective-n_max
votes and of the consensus.
"""

from __future__ import annotations

from typing import Any

from tqdm import tqdm

from swarm.runtime import PEER_RULES
from swarm.studies.context import StudyContext, StudyResult, one_torch_thread
from swarm.studies.loss import Tally, loss_rng, run_episode
from swarm.studies.tables import clean, markdown_table

ROBOTS = 8
SCENARIO = 3
DROPS = (0.0, 0.3)
EPISODES = 6


def run(ctx: StudyContext) -> StudyResult:
    with one_torch_thread():
        return _run(ctx)


def _run(ctx: StudyContext) -> StudyResult:
    bank = ctx.bank()
    n_max = bank.config.n_max
    robots = int(ctx.option("crowd_robots", ROBOTS))
    # In-process peers cost ~10x the batched evaluator: at most EPISODES unless asked.
    n_eps = int(ctx.option("crowd_episodes", min(EPISODES, ctx.episodes)))
    eps = ctx.eval_episodes(SCENARIO, robots, episodes=n_eps)
    top = f"collective-{n_max}"
    rows: list[dict[str, Any]] = []
    for drop in DROPS:
        for rule in PEER_RULES:
            tally = Tally()
            for e, ep in enumerate(tqdm(eps, desc=f"crowd {rule} p={drop:g}",
                                        disable=not ctx.progress)):
                # The same loss draws for both rules: they differ only in the rule.
                run_episode(bank, ep, drop, loss_rng(ctx.seed, e, drop), tally,
                            peer_rule=rule)
            row: dict[str, Any] = {"rule": rule, "drop": drop}
            for m in (top, "consensus"):
                s = tally.samples[m]
                row[m.replace("-", "_") + "_samples"] = s
                row[m.replace("-", "_")] = tally.hits[m] / s if s else None
            rows.append(row)
    rows = clean(rows)
    key = top.replace("-", "_")
    head = ["rule", "drop", f"{top} votes", f"{top} acc", "consensus acc"]
    table = [[r["rule"], f"{r['drop']:g}", r[f"{key}_samples"], _pct(r[key]),
              _pct(r["consensus"])] for r in rows]
    md = (f"{robots} robots (scenario {SCENARIO}), {len(eps)} episodes, in-process peers, "
          f"n_max {n_max}: which peers enter the mean\n\n" + markdown_table(head, table))
    return StudyResult("crowd", {"rows": rows, "robots": robots, "scenario": SCENARIO,
                                 "episodes": len(eps), "seed": ctx.seed, "n_max": n_max},
                       md)


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.2f}"
