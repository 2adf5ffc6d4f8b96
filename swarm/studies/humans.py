"""``humans``: three workers at once on scenario 3 with 4 robots, per robot, model and worker.

Each worker has its own star graphs and models (the pipeline already runs per human); the
global id is the one the simulator's tracker reports, standing in for the paper's
clothing-colour assignment. Two banks trained on demand with the same data and budget:
``single`` on the simulator's 1-worker episodes as they are (always the yellow worker, the
paper's situation) and ``varied`` on the same episodes with random clothing colours
(:mod:`swarm.data.appearance`). ``rows`` are the varied bank's; the single bank's are in
``single_rows``, and the shipped bank's (trained on 1 yellow worker, 60 episodes of each
scenario, full budget) in ``shipped_rows``. The consensus is shared by all robots without
loss, so it is one figure per worker, repeated per robot as in the paper's table.
"""

from __future__ import annotations

from typing import Any

from tqdm import tqdm

from swarm import paper
from swarm.config import BankConfig
from swarm.evaluate import EpisodePredictions, predict_episode
from swarm.studies.cache import Variant, get_bank
from swarm.studies.context import StudyContext, StudyResult
from swarm.studies.metrics import only_human, only_robot, pooled
from swarm.studies.tables import beside, clean, markdown_table, pct

SCENARIO = 3
HUMANS = 3
MODELS = [("gnn", "gnn"), ("ego", "ego_t"), ("collective", "collective_t"),
          ("consensus", "consensus")]


def variants() -> dict[str, Variant]:
    return {"varied": Variant("humans-varied", BankConfig(), augment="recolour"),
            "single": Variant("humans-single", BankConfig())}


def per_human_rows(preds: list[EpisodePredictions], robots: list[str],
                   humans: list[tuple[int, str]]) -> list[dict[str, Any]]:
    rows = []
    for r, name in [*enumerate(robots), (None, "overall")]:
        for hi, (hid, colour) in enumerate(humans):
            sub = [only_human(p if r is None else only_robot(p, r), hi) for p in preds]
            acc = pooled(sub)
            for model, key in MODELS:
                rows.append({"robot": name, "model": model, "human": hid, "colour": colour,
                             "acc": acc[key]})
    return rows


def run(ctx: StudyContext) -> StudyResult:
    eps = ctx.eval_episodes(SCENARIO, 4, HUMANS)
    robots = eps[0].robots
    colours = eps[0].meta.get("human_colors") or ["?"] * HUMANS
    humans = list(zip(eps[0].humans, colours, strict=True))
    out: dict[str, list[dict[str, Any]]] = {}
    paths = {}
    banks: list[tuple[str, Variant | None]] = [*variants().items(), ("shipped", None)]
    for tag, v in banks:
        bank = ctx.bank() if v is None else get_bank(ctx, v)
        paths[tag] = "shipped" if v is None else str(v.path(ctx))
        preds = [predict_episode(bank, ep) for ep in tqdm(eps, desc=f"humans: {tag}",
                                                         disable=not ctx.progress)]
        out[tag] = clean(per_human_rows(preds, robots, humans))
    table = []
    for name in [*robots, "overall"]:
        for model, _ in MODELS:
            cells: list[Any] = [name, model]
            ref = paper.HUMANS.get(name, {}).get(model)
            for hi, (hid, _) in enumerate(humans):
                a = next(x["acc"] for x in out["varied"] if x["robot"] == name
                         and x["model"] == model and x["human"] == hid)
                b, c = (next(x["acc"] for x in out[t] if x["robot"] == name
                              and x["model"] == model and x["human"] == hid)
                        for t in ("single", "shipped"))
                p = ref[hi] if ref and hi < len(ref) else None
                cells.append(f"{beside(a, p)} / {pct(b)} / {pct(c)}")
            table.append(cells)
    head = ["Robot", "Model", *(f"Human {h} ({c})" for h, c in humans)]
    md = (f"Scenario {SCENARIO}, 4 robots, {HUMANS} workers at once, {len(eps)} episodes; "
          "accuracy %: varied-appearance bank (paper's, trained on yellow only) / "
          "single-appearance bank / shipped bank (1 worker, yellow)\n\n"
          + markdown_table(head, table))
    payload = {"rows": out["varied"], "single_rows": out["single"],
               "shipped_rows": out["shipped"], "banks": paths,
               "scenario": SCENARIO, "episodes": len(eps), "seed": ctx.seed,
               "humans": [{"human": h, "colour": c} for h, c in humans],
               "train": ctx.train.as_dict()}
    return StudyResult("humans", payload, md)
