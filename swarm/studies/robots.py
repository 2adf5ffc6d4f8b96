"""``robots``: the per-robot breakdown of scenario 3 (the paper's Table 2), plus the ego and
collective confusion matrices that the paper's Figure 4 draws for the two close stations."""

from __future__ import annotations

from tqdm import tqdm

from swarm import paper
from swarm.evaluate import predict_episode
from swarm.studies.context import StudyContext, StudyResult
from swarm.studies.metrics import confusion, only_robot, pooled
from swarm.studies.tables import clean, paired_table

COLUMNS = [("GNN", "gnn"), ("Ego t", "ego_t"), ("Ego [1,n]", "ego_h"),
           ("Coll. t", "collective_t"), ("Coll. [1,n]", "collective_h"),
           ("Consensus", "consensus")]
SCENARIO = 3


def run(ctx: StudyContext) -> StudyResult:
    robots = int(ctx.option("robots", 4))
    bank = ctx.bank()
    eps = ctx.eval_episodes(SCENARIO, robots)
    preds = [predict_episode(bank, ep) for ep in tqdm(eps, desc="robots: evaluate",
                                                     disable=not ctx.progress)]
    names = eps[0].robots
    rows = []
    for r, name in enumerate(names):
        acc = pooled(only_robot(p, r) for p in preds)
        rows.append({"robot": name, **{k: acc[k] for _, k in COLUMNS}})
    acc = pooled(preds)
    rows.append({"robot": "overall", **{k: acc[k] for _, k in COLUMNS}})
    rows = clean(rows)
    conf = {w: confusion(preds, w).tolist() for w in ("ego", "collective")}
    md = (f"Scenario {SCENARIO}, {robots} robots, {len(eps)} episodes, accuracy % ours "
          "(paper's, 3 robots)\n\n" + paired_table("Robot", rows, "robot", COLUMNS, paper.ROBOTS))
    figures = []
    if ctx.out is not None:
        from swarm.studies.figures import plot_confusion

        figures.append(plot_confusion(conf, ctx.out / "confusion_close_stations.png"))
    payload = {"rows": rows, "confusion": conf, "scenario": SCENARIO, "robots": robots,
               "episodes": len(eps), "seed": ctx.seed}
    return StudyResult("robots", payload, md, figures)
