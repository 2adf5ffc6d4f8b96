"""``window`` (1, 2, 3 s) and ``frames`` (3, 5, 10 per window) on scenario 3 with 4 robots.

Every point is a bank trained on demand with the same reduced budget (cached), so that the
comparison is between window settings and not between training budgets; the shared point
(2 s, 10 frames) is one bank.
"""

from __future__ import annotations

from typing import Any

from tqdm import tqdm

from swarm.config import BankConfig
from swarm.evaluate import evaluate
from swarm.studies.cache import Variant, get_bank
from swarm.studies.context import StudyContext, StudyResult
from swarm.studies.tables import clean, paired_table

SCENARIO = 3
COLUMNS = [("Ego t", "ego_t"), ("Coll. t", "collective_t"), ("Coll. [1,n]", "collective_h")]
SWEEPS: dict[str, dict[str, Any]] = {
    "window": {"field": "seconds", "values": (1.0, 2.0, 3.0), "xlabel": "window (s)",
               "figure": "accuracy_vs_window.png"},
    "frames": {"field": "frames", "values": (3, 5, 10), "xlabel": "frames per 2 s window",
               "figure": "accuracy_vs_frames.png"},
}


def variant(window_s: float = 2.0, frames: int = 10) -> Variant:
    return Variant(f"w{window_s:g}s-f{frames}", BankConfig(window_s=window_s, frames=frames))


def run_sweep(ctx: StudyContext, which: str) -> StudyResult:
    sw = SWEEPS[which]
    eps = ctx.eval_episodes(SCENARIO, 4)
    rows, banks = [], []
    for x in tqdm(ctx.option(which, sw["values"]), desc=f"{which}",
                  disable=not ctx.progress):
        v = variant(window_s=float(x)) if which == "window" else variant(frames=int(x))
        acc = evaluate(get_bank(ctx, v), eps)
        rows.append({sw["field"]: x, **{f: acc[f] for _, f in COLUMNS}})
        banks.append(str(v.path(ctx)))
    rows = clean(rows)
    md = (f"Scenario {SCENARIO}, 4 robots, {len(eps)} episodes, banks trained on demand "
          f"({ctx.train.episodes} episodes of scenario(s) {list(ctx.train.scenarios)}, "
          f"{_budget(ctx)} each); accuracy %. The paper shows this as a figure only.\n\n"
          + paired_table(sw["field"].capitalize(), rows, sw["field"], COLUMNS))
    figures = []
    if ctx.out is not None:
        from swarm.studies.figures import plot_sweep

        figures.append(plot_sweep(rows, sw["field"], COLUMNS, ctx.out / sw["figure"],
                                  sw["xlabel"], f"scenario {SCENARIO}, {len(eps)} episodes"))
    payload = {"rows": rows, "scenario": SCENARIO, "episodes": len(eps), "seed": ctx.seed,
               "banks": banks, "train": ctx.train.as_dict()}
    return StudyResult(which, payload, md, figures)


def run_window(ctx: StudyContext) -> StudyResult:
    return run_sweep(ctx, "window")


def run_frames(ctx: StudyContext) -> StudyResult:
    return run_sweep(ctx, "frames")


def _budget(ctx: StudyContext) -> str:
    b = ctx.train
    caps = f"at most {b.gcn_epochs}/{b.gru_epochs}/{b.cnn_epochs} GCN/GRU/1D-CNN epochs"
    return caps if b.budget_s is None else f"{caps}, {b.budget_s:g} s"
