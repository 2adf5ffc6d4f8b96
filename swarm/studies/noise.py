"""The paper's camera-noise table (``swarm eval noise``): damage travels from the pixels to the
GNN, the ego-GRU and the consensus.

Set-up (docs/camera.md, "the noise study"): scenario 2 (static robots), 3 robots, every robot on
the pixel detector; ONE robot's camera (the ego robot, default r1) is damaged at each level, its
peers' stay clean. That reading fits the paper's figures: its ego accuracy collapses (87 -> 20)
while its consensus barely moves (92 -> 88), which is what happens when the robot whose ego
model is scored goes blind and its neighbours still see. The same episode seeds run at every
level, so only the damage differs (``record_levels``: one run of the world, the ego robot's clean
image damaged at every level, in ``sim_bridge.noise_episodes``, handed in as a
:class:`LevelSource`). The bank is evaluated in process (swarm.evaluate, no loss).

Every figure is of the ego robot, over **every frame** of every episode (T frames x humans):

* ``human_detection_rate``: share of frames in which it reports the worker (with keypoints);
  ``failed_detections`` = 1 - that.
* ``detection_conf``: mean confidence of all its detections (worker and objects);
  ``mean_nodes``: mean graph size (worker + objects) over the frames in which it sees the worker.
* ``gnn``, ``ego``: its GNN / ego-GRU prediction at frame t is right. A frame in which it does
  not see the worker has no prediction and counts as **wrong**: a blind robot's own models
  have nothing to say. ``gnn_seen``, ``ego_seen``: the same over the frames it sees only.
* ``ego_conf``: mean confidence of its ego-GRU over the frames it sees.
* ``consensus``: the consensus it holds at frame t is right, over every frame. Without loss it
  holds every robot's vote, so when its own camera sees nothing the consensus of its peers'
  votes is its answer; a frame in which no robot sees the worker counts as wrong.
* ``vote``: its own vote (collective-GRU when peers delivered, else ego), every frame.
"""

from __future__ import annotations

import logging
import math
import os
import shlex
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from typing import Any, Protocol

import numpy as np
from tqdm import tqdm

from swarm.bundle import ModelBank
from swarm.data.episode import Episode
from swarm.evaluate import EpisodePredictions, predict_episode
from swarm.seeds import episode_seeds, noise_study_seed
from swarm.studies.context import StudyContext, StudyResult

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class NoiseLevel:
    """One damage level of the ego robot's camera: box blur and Gaussian noise (8-bit std)."""

    blur_kernel_px: int
    noise_std_8bit: float

    @property
    def name(self) -> str:
        return f"blur {self.blur_kernel_px} noise {self.noise_std_8bit:g}"


# Clean to nearly blind, chosen (docs/camera.md) so that failed detections rise about like the
# paper's 28% -> 51% -> 72% -> 95% on its static 3-robot set-up.
NOISE_LEVELS: tuple[NoiseLevel, ...] = (
    NoiseLevel(0, 0.0), NoiseLevel(3, 70.0), NoiseLevel(3, 90.0), NoiseLevel(3, 170.0))

# Keys of a row that are fractions (the table prints them as percent).
ROW_KEYS = ("failed_detections", "detection_conf", "mean_nodes", "human_detection_rate", "gnn",
            "ego", "ego_conf", "consensus")


@dataclass(frozen=True)
class NoiseEvalConfig:
    seed: int = 0
    episodes: int = 6
    seconds: float = 30.0
    robots: int = 3
    scenario: int = 2
    ego_robot: str = "r1"
    levels: tuple[NoiseLevel, ...] = NOISE_LEVELS
    workers: int | None = None

    def __post_init__(self) -> None:
        if self.episodes < 1 or self.seconds <= 0:
            raise ValueError("episodes must be >= 1 and seconds > 0")
        if not 2 <= self.robots <= 6:
            raise ValueError("the noise study needs 2..6 robots (one damaged, peers clean)")
        if self.ego_robot not in [f"r{i + 1}" for i in range(self.robots)]:
            raise ValueError(f"ego robot {self.ego_robot!r} is not one of r1..r{self.robots}")
        if not self.levels:
            raise ValueError("give at least one noise level")

    @property
    def episode_seed(self) -> int:
        """One seed per study seed, shared by every level; far from training seeds' tags."""
        return noise_study_seed(self.seed, self.scenario)


def _frac(hits: float, total: float) -> float | None:
    return None if total == 0 else round(float(hits) / float(total), 4)


def level_row(level: NoiseLevel, episodes: Sequence[Episode],
              preds: Sequence[EpisodePredictions], ego_robot: str) -> dict[str, Any]:
    """The table's row of one level (definitions in the module docstring)."""
    c: dict[str, float] = dict.fromkeys(
        ("frames", "seen", "gnn", "ego", "vote", "consensus", "covered", "conf_sum", "conf_n",
         "nodes_sum", "ego_conf_sum", "peers_seen", "peer_frames"), 0.0)
    for ep, p in zip(episodes, preds, strict=True):
        r = ep.robots.index(ego_robot)
        y = p.label  # (T, H)
        seen = p.seen[r]
        c["frames"] += y.size
        c["seen"] += seen.sum()
        c["gnn"] += ((p.gnn[r] == y) & seen).sum()
        c["ego"] += ((p.ego[r, ..., 0] == y) & seen).sum()
        c["vote"] += ((p.vote[r] == y) & seen).sum()
        c["consensus"] += (p.consensus == y).sum()
        c["covered"] += (p.consensus >= 0).sum()
        if p.ego_conf is not None:
            c["ego_conf_sum"] += p.ego_conf[r][seen].sum()
        others = np.delete(p.seen, r, axis=0)
        c["peers_seen"] += others.sum()
        c["peer_frames"] += others.size
        mine = ep.det_rf[:, 0] == r
        c["conf_sum"] += ep.det_conf[mine].sum()
        c["conf_n"] += mine.sum()
        # Graph size = the worker + every object the robot reports in a frame that sees him.
        objects = np.bincount(ep.det_rf[mine & (ep.det_cls > 0), 1], minlength=ep.num_frames)
        seen_frames = seen.any(axis=1)
        c["nodes_sum"] += (1 + objects[seen_frames]).sum() * 1.0
    hdr = _frac(c["seen"], c["frames"]) or 0.0
    n_seen_frames = c["seen"]
    return {
        "blur": level.blur_kernel_px, "noise": level.noise_std_8bit, "ego_robot": ego_robot,
        "frames": int(c["frames"]),
        "failed_detections": round(1.0 - hdr, 4), "human_detection_rate": hdr,
        "detection_conf": _frac(c["conf_sum"], c["conf_n"]),
        "mean_nodes": _frac(c["nodes_sum"], n_seen_frames),
        "gnn": _frac(c["gnn"], c["frames"]), "ego": _frac(c["ego"], c["frames"]),
        "ego_conf": _frac(c["ego_conf_sum"], n_seen_frames),
        "consensus": _frac(c["consensus"], c["frames"]),
        "gnn_seen": _frac(c["gnn"], n_seen_frames), "ego_seen": _frac(c["ego"], n_seen_frames),
        "vote": _frac(c["vote"], c["frames"]),
        "consensus_covered": _frac(c["covered"], c["frames"]),
        "peers_human_detection_rate": _frac(c["peers_seen"], c["peer_frames"]),
    }


class LevelSource(Protocol):
    """One episode per level of ``cfg`` from the simulator episode ``seed`` (the same walks,
    only the ego robot's camera damage differs): ``sim_bridge.noise_episodes.record_levels``.
    Picklable (a module-level function): the episodes are recorded in worker processes."""

    def __call__(self, cfg: NoiseEvalConfig, seed: int) -> list[Episode]: ...


def run_noise_eval(bank: ModelBank, cfg: NoiseEvalConfig, record_levels: LevelSource,
                   progress: bool = False) -> dict[str, Any]:
    """Record the episodes (same seeds at every level), evaluate ``bank``; the JSON payload."""
    t0 = time.perf_counter()
    seeds = episode_seeds(cfg.episode_seed, cfg.episodes)
    workers = max(1, min(cfg.workers or min(2, os.cpu_count() or 1), cfg.episodes))
    bar = tqdm(total=cfg.episodes, desc="noise study episodes", disable=not progress)
    per_episode: list[list[Episode]] = []
    if workers == 1:
        for s in seeds:
            per_episode.append(record_levels(cfg, s))
            bar.update()
    else:
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            for eps in pool.map(record_levels, [cfg] * len(seeds), seeds):
                per_episode.append(eps)
                bar.update()
    bar.close()
    t_gen = time.perf_counter() - t0
    rows = []
    for i, level in enumerate(cfg.levels):
        eps = [e[i] for e in per_episode]
        preds = [predict_episode(bank, ep) for ep in eps]
        row = level_row(level, eps, preds, cfg.ego_robot)
        row["level"] = i + 1
        rows.append(row)
        log.info("level %d (%s): failed detections %.3f, ego %.3f, consensus %.3f", i + 1,
                 level.name, row["failed_detections"], row["ego"] or 0.0,
                 row["consensus"] or 0.0)
    conf = asdict(cfg)
    conf["levels"] = [asdict(lv) for lv in cfg.levels]
    return {"rows": rows, "config": conf, "episode_seed": cfg.episode_seed,
            "episode_seeds": seeds, "generate_s": round(t_gen, 1),
            "elapsed_s": round(time.perf_counter() - t0, 1)}


def _cell(key: str, v: float | None) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if key == "mean_nodes":
        return f"{v:.1f}"
    if key == "ego_conf":
        return f"{v:.2f}"
    return f"{100 * v:.1f}"


_LABELS = {"failed_detections": "Failed detections (%)",
           "detection_conf": "Avg detection conf (%)", "mean_nodes": "Avg number of nodes",
           "human_detection_rate": "Human detection rate (%)", "gnn": "GNN accuracy (%)",
           "ego": "Ego-GRU accuracy (%)", "ego_conf": "Ego-GRU conf",
           "consensus": "Consensus accuracy (%)"}


def noise_table_markdown(rows: Sequence[dict[str, Any]], paper: bool = True) -> str:
    """The study as a markdown table, one column per level: "ours (paper)" in each cell when
    ``paper`` and the study has the paper's four levels."""
    from swarm import paper as ref

    with_ref = paper and len(rows) == len(ref.NOISE_LEVELS)
    head = ["Metrics"]
    for i, r in enumerate(rows):
        h = f"Blur {r['blur']} noise {r['noise']:g}"
        if with_ref:
            pb, pn = ref.NOISE_LEVELS[i]
            h += f" (paper: {pb} / {pn:g})"
        head.append(h)
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for key in ROW_KEYS:
        cells = [_LABELS[key]]
        for i, r in enumerate(rows):
            cell = _cell(key, r.get(key))
            if with_ref:
                pv = ref.NOISE[key][i]
                cell += f" ({pv:.2f})" if key == "ego_conf" else f" ({pv:g})"
            cells.append(cell)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def noise_report_markdown(cfg: NoiseEvalConfig, payload: dict[str, Any]) -> str:
    """The set-up in one line, then :func:`noise_table_markdown` (ours beside the paper's)."""
    return (f"{cfg.ego_robot}'s camera damaged, its peers clean; scenario {cfg.scenario}, "
            f"{cfg.robots} robots, {cfg.episodes} x {cfg.seconds:g} s episodes per level, "
            f"seed {cfg.seed}, pixel detector ({payload['elapsed_s']:.0f} s). Ours (paper).\n\n"
            + noise_table_markdown(payload["rows"]))


def run(ctx: StudyContext) -> StudyResult:
    """The study as ``swarm eval all`` runs it: ``ctx.sources["noise_levels"]`` records the
    episodes, ``noise_episodes`` (default 6) per level, seed ``ctx.seed``."""
    episodes = ctx.option("noise_episodes", 6)
    cfg = NoiseEvalConfig(seed=ctx.seed, episodes=episodes, workers=ctx.option("workers", None))
    payload = run_noise_eval(ctx.bank(), cfg, ctx.sources["noise_levels"], progress=ctx.progress)
    cmd = shlex.join(["swarm", "eval", "noise", "--seed", str(ctx.seed), "--episodes",
                      str(episodes)])
    return StudyResult("noise", payload, noise_report_markdown(cfg, payload), command=cmd)
