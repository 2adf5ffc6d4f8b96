"""``errors``: where the models go wrong, by seconds since the worker's destination changed.

The label switches the moment a worker sets off for the next station (docs/world.md), when
nothing in the past window can know the new destination yet; and assembly and manufacturing
stand 2.6 m apart, so a walk towards them stays ambiguous for a while. This study pools scenario
3's robot-frames (a robot that sees the worker) by whole seconds since the last label change
and reports each model's accuracy per bucket, the walking/dwelling split, and the share of all
collective errors that confuse the two close stations: it tells a user how much of the
remaining error is the task's and how much the models'.
"""

from __future__ import annotations

import numpy as np
from tqdm import tqdm

from swarm.evaluate import EpisodePredictions, predict_episode
from swarm.studies.context import StudyContext, StudyResult
from swarm.studies.tables import clean, markdown_table, pct

SCENARIO = 3
MAX_BUCKET_S = 12  # the last bucket pools everything from 12 s on
CLOSE_STATIONS = (2, 3)
MODELS = ("gnn", "ego_t", "collective_t", "cvm")


def seconds_since_change(label: np.ndarray, fps: float) -> np.ndarray:
    """label (T,) -> (T,) whole seconds since the label last changed (episode start counts as
    a change), capped at MAX_BUCKET_S."""
    since = np.zeros(len(label), dtype=np.int64)
    for t in range(1, len(label)):
        since[t] = 0 if label[t] != label[t - 1] else since[t - 1] + 1
    return np.minimum(since // round(fps), MAX_BUCKET_S)


def _hits(p: EpisodePredictions, walking: np.ndarray, fps: float) -> dict[str, np.ndarray]:
    """Per robot-frame (seen, human 0) arrays: bucket, walking, label, each model's hit, and
    whether the collective ran and what it said."""
    lab = p.label[:, 0]
    r, t = np.nonzero(p.seen[:, :, 0])
    coll = p.n_robots[r, t, 0] >= 2
    return {
        "bucket": seconds_since_change(lab, fps)[t],
        "walking": walking[t, 0].astype(bool),
        "label": lab[t],
        "gnn": p.gnn[r, t, 0] == lab[t],
        "ego_t": p.ego[r, t, 0, 0] == lab[t],
        "collective_t": np.where(coll, p.collective[r, t, 0, 0] == lab[t], False),
        "coll_on": coll,
        "coll_pred": p.collective[r, t, 0, 0],
        "cvm": p.cvm[r, t, 0] == lab[t],
    }


def _acc(d: dict[str, np.ndarray], sel: np.ndarray) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for m in MODELS:
        s = sel & d["coll_on"] if m == "collective_t" else sel
        out[m] = float(d[m][s].mean()) if s.any() else None
    return out


def run(ctx: StudyContext) -> StudyResult:
    robots = int(ctx.option("robots", 4))
    bank = ctx.bank()
    fps = bank.config.fps
    eps = ctx.eval_episodes(SCENARIO, robots)
    parts = [_hits(predict_episode(bank, ep), ep.truth_walking, fps)
             for ep in tqdm(eps, desc="errors: evaluate", disable=not ctx.progress)]
    d = {k: np.concatenate([x[k] for x in parts]) for k in parts[0]}
    rows = []
    for b in range(MAX_BUCKET_S + 1):
        sel = d["bucket"] == b
        rows.append({"since_s": b, "samples": int(sel.sum()), **_acc(d, sel)})
    split = {("walking" if w else "dwelling"): {"samples": int((d["walking"] == w).sum()),
                                                **_acc(d, d["walking"] == w)}
             for w in (True, False)}
    wrong = d["coll_on"] & ~d["collective_t"]
    close = wrong & np.isin(d["label"], CLOSE_STATIONS) & np.isin(d["coll_pred"], CLOSE_STATIONS)
    close_share = float(close.sum() / wrong.sum()) if wrong.any() else None
    early = wrong & (d["bucket"] < 2)
    early_share = float(early.sum() / wrong.sum()) if wrong.any() else None
    rows, split = clean(rows), clean(split)
    table = markdown_table(
        ["Seconds since the label changed", "Samples", "GNN", "Ego t", "Coll. t", "CVM"],
        [[f"{r['since_s']}{'+' if r['since_s'] == MAX_BUCKET_S else ''}", r["samples"],
          *(pct(r[m]) for m in MODELS)] for r in rows]
        + [[k, v["samples"], *(pct(v[m]) for m in MODELS)] for k, v in split.items()])
    md = (f"Scenario {SCENARIO}, {robots} robots, {len(eps)} episodes; accuracy % per "
          "robot-frame in which the robot sees the worker (Coll. t: where a peer delivered).\n\n"
          + table + "\n\n"
          f"Of the collective model's errors, {pct(close_share)} % confuse assembly and "
          f"manufacturing (the two close stations) and {pct(early_share)} % fall in the first "
          "two seconds after the worker set off.")
    payload = {"rows": rows, "split": split, "close_station_error_share": close_share,
               "first_2s_error_share": early_share, "scenario": SCENARIO, "robots": robots,
               "episodes": len(eps), "seed": ctx.seed}
    return StudyResult("errors", payload, md)
