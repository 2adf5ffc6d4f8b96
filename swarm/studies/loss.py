"""``loss``: a static 4-robot swarm under Bernoulli packet loss, run the way the peers run it.

Every robot is a :class:`~swarm.runtime.RobotPerception`. Per frame and human, each robot that
sees the human sends its embedding, and then its vote, to every other robot; each message
reaches each receiver with probability 1 - p (an independent draw per message, from one
Generator seeded by (seed, episode, p)). A robot that does not see the human sends nothing
(missed detections remove contributions). Each robot then decides with what actually arrived:
ego without peer embeddings, collective-min(1 + k, n_max) with k of them (the runtime's rule),
and runs the consensus over its own vote and the votes that reached it, as the peer does.

Rows count, per model, the robot-frames on which that model was the one in use: ``gnn`` every
robot-frame that sees the human (it runs on every frame), ``ego`` and ``collective-n`` the
robot-frames in that mode, ``consensus`` every robot-frame with a decision (own vote or
received ones). With ``ctx.out`` set, each robot's decisions are also written as peer JSON log
lines (``peer.logs`` schema: ``event`` "decision" with ``mode``, ``n``, ``voters``) under
``out/logs/drop<p>/``, for ``swarm plot timeline``.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from swarm import paper
from swarm.bundle import ModelBank
from swarm.consensus import SimpleVote, consensus
from swarm.data.episode import Episode
from swarm.runtime import RobotPerception, Vote
from swarm.studies.context import StudyContext, StudyResult, one_torch_thread
from swarm.studies.tables import beside, clean, markdown_table

DEFAULT_DROPS = (0.0, 0.3)
# Static robots: scenarios 1 and 2 have them; the paper does not say which it used.
DEFAULT_SCENARIO = 1


@dataclass
class Tally:
    """(hits, samples) per model name."""

    hits: Counter[str] = field(default_factory=Counter)
    samples: Counter[str] = field(default_factory=Counter)

    def add(self, model: str, ok: bool) -> None:
        self.samples[model] += 1
        self.hits[model] += int(ok)


def loss_rng(seed: int, episode: int, drop: float) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, episode, round(drop * 1e6)]))


def run_episode(bank: ModelBank, ep: Episode, drop: float, rng: np.random.Generator,
                tally: Tally, logs: dict[str, list[dict[str, Any]]] | None = None,
                peer_rule: str = "all") -> None:
    """Play one episode through R in-process peers with loss ``drop``; counts into ``tally``.
    ``peer_rule``: which peers enter the mean beyond n_max (swarm.runtime.PEER_RULES); "best"
    scores each peer by its visibility now x the confidence of its last vote that arrived."""
    if not 0.0 <= drop <= 1.0:
        raise ValueError(f"drop must be within [0, 1], got {drop}")
    names = ep.robots
    R = len(names)
    peers = [RobotPerception(bank, r, peer_rule) for r in names]
    off_diag = ~np.eye(R, dtype=bool)
    # last_conf[i][(j, h)]: confidence of robot j's last vote on h that reached robot i.
    last_conf: list[dict[tuple[int, int], float]] = [{} for _ in range(R)]
    for frame_obs in ep.observations():
        f = frame_obs[0].frame
        frames = [p.embed(o) for p, o in zip(peers, frame_obs, strict=True)]
        for hi, h in enumerate(ep.humans):
            label = int(ep.truth_label[f, hi])
            # arrive[i, j]: robot j's message reached robot i (drawn for every pair, always,
            # so that the draws do not depend on who saw the human).
            emb_ok = (rng.random((R, R)) >= drop) & off_diag
            vote_ok = (rng.random((R, R)) >= drop) & off_diag
            votes: list[Vote | None] = []
            for i, p in enumerate(peers):
                js = [j for j in range(R) if emb_ok[i, j] and h in frames[j]]
                got = {names[j]: frames[j][h].embedding for j in js}
                scores = {names[j]: frames[j][h].visibility * last_conf[i].get((j, h), 1.0)
                          for j in js}
                v = p.decide(h, f, got, scores)
                votes.append(v)
                if h in frames[i]:
                    tally.add("gnn", frames[i][h].gnn_pred == label)
                if v is not None:
                    tally.add(v.mode, v.pred == label)
            for i in range(R):
                ballots = [(i, votes[i])] if votes[i] is not None else []
                ballots += [(j, votes[j]) for j in range(R)
                            if vote_ok[i, j] and votes[j] is not None]
                for j, v in ballots:
                    last_conf[i][(j, h)] = float(v.conf)
                if not ballots:
                    continue
                res = consensus([SimpleVote(v.pred, v.conf, v.vis) for _, v in ballots],
                                bank.config.w_v, bank.config.w_c)
                tally.add("consensus", res.pred == label)
                if logs is not None:
                    own = votes[i]
                    logs[names[i]].append({
                        "robot": names[i], "event": "decision", "human": h, "frame": f,
                        "pred": res.pred, "n": res.n, "voters": [names[j] for j, _ in ballots],
                        "seen": own is not None, "vote": None if own is None else own.pred,
                        "conf": None if own is None else round(own.conf, 4),
                        "mode": None if own is None else own.mode, "label": label,
                        "t": round(f / ep.fps, 3)})


def model_names(n_max: int) -> list[str]:
    return ["gnn", "ego", *(f"collective-{n}" for n in range(2, n_max + 1)), "consensus"]


def write_logs(logs: dict[str, list[dict[str, Any]]], root: Path) -> list[Path]:
    root.mkdir(parents=True, exist_ok=True)
    paths = []
    for robot, lines in logs.items():
        path = root / f"{robot}.jsonl"
        path.write_text("".join(json.dumps(x, separators=(",", ":")) + "\n" for x in lines))
        paths.append(path)
    return paths


def run(ctx: StudyContext) -> StudyResult:
    with one_torch_thread():
        return _run(ctx)


def _run(ctx: StudyContext) -> StudyResult:
    drops: Sequence[float] = ctx.option("drop", DEFAULT_DROPS)
    scenario = int(ctx.option("scenario", DEFAULT_SCENARIO))
    bank = ctx.bank()
    # Per-frame peers cost ~10x the batched evaluator: fewer episodes by default (--loss-episodes).
    eps = ctx.eval_episodes(scenario, 4, episodes=ctx.option("loss_episodes", None))
    rows: list[dict[str, Any]] = []
    figures: list[Path] = []
    for drop in drops:
        tally = Tally()
        logs: dict[str, list[dict[str, Any]]] = {r: [] for r in eps[0].robots}
        for e, ep in enumerate(tqdm(eps, desc=f"loss p={drop:g}", disable=not ctx.progress)):
            # Only the first episode's decisions are logged: a timeline of one run.
            run_episode(bank, ep, drop, loss_rng(ctx.seed, e, drop), tally,
                        logs if e == 0 else None)
        for m in model_names(bank.config.n_max):
            s = tally.samples[m]
            rows.append({"model": m, "drop": drop, "samples": s,
                         "acc": tally.hits[m] / s if s else None})
        if ctx.out is not None:
            paths = write_logs(logs, ctx.out / "logs" / f"drop{drop:g}")
            from swarm.studies.figures import plot_timeline
            from swarm.studies.timeline import read_logs

            figures.append(plot_timeline(read_logs(paths),
                                         ctx.out / f"timeline_drop{drop:g}.png",
                                         title=f"scenario {scenario}, drop {drop:g}, "
                                               "in-process peers, episode 1"))
    rows = clean(rows)
    table = []
    for m in model_names(bank.config.n_max):
        cells: list[Any] = [m]
        for drop in drops:
            r = next(x for x in rows if x["model"] == m and x["drop"] == round(drop, 4))
            ref = paper.LOSS.get(m, {}).get(drop)
            cells.append(f"{r['samples']} ({ref[0]})" if ref else str(r["samples"]))
            cells.append(beside(r["acc"], ref[1] if ref else None))
        table.append(cells)
    head = ["Model"] + [h for d in drops for h in (f"samples p={d:g}", f"acc p={d:g}")]
    md = (f"Static 4 robots (scenario {scenario}), {len(eps)} episodes, in-process peers; "
          "ours (paper's; its samples are frames of one run)\n\n" + markdown_table(head, table))
    payload = {"rows": rows, "scenario": scenario, "episodes": len(eps), "seed": ctx.seed,
               "drops": list(drops)}
    return StudyResult("loss", payload, md, figures)
