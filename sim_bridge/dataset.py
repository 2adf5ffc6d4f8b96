"""Data sets: many episodes of one scenario, split by episode into train/val/test.

``generate_dataset`` writes ``out/{train,val,test}/ep_XXXXX.npz`` plus ``out/dataset.json``
(what was generated, with which seed); ``dataset_stats`` summarises a written data set.
Episodes run in worker processes; each episode's seed comes from the data set's seed alone, so
the same seed gives the same files whatever the number of workers.
"""

from __future__ import annotations

import json
import logging
import os
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from sim_bridge.episodes import EpisodeSpec, record_episode
from swarm.classes import NUM_ACTIONS
from swarm.data.episode import SPLITS, Episode, episode_paths
from swarm.seeds import episode_seeds

log = logging.getLogger(__name__)

_WORLD_CACHE: dict[EpisodeSpec, Any] = {}


def _run(spec: EpisodeSpec, seed: int) -> Episode:
    # Building a world plans the distance fields once; reuse it for every episode in a worker.
    # Episodes are labelled by true worker: recorded from oracle ids, with the spec's pose noise.
    spec = spec.training()
    world = _WORLD_CACHE.get(spec)
    if world is None:
        world = _WORLD_CACHE[spec] = spec.world()
    return record_episode(world, seed, spec.seconds)


def split_of(index: int, episodes: int, fractions: tuple[float, float, float]) -> str:
    """Which split episode ``index`` of ``episodes`` belongs to (contiguous blocks)."""
    n_train = round(episodes * fractions[0])
    n_val = round(episodes * fractions[1])
    if episodes >= 3:
        n_train = min(max(n_train, 1), episodes - 2)
        n_val = max(n_val, 1)
    if index < n_train:
        return "train"
    return "val" if index < n_train + n_val else "test"


def generate_episodes(spec: EpisodeSpec, episodes: int, seed: int, workers: int | None = None,
                      progress: bool = False, desc: str = "episodes") -> list[Episode]:
    """Generate ``episodes`` episodes in memory (in order)."""
    seeds = episode_seeds(seed, episodes)
    workers = _workers(workers, episodes)
    if workers <= 1:
        return [_run(spec, s) for s in tqdm(seeds, desc=desc, disable=not progress)]
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        return list(tqdm(pool.map(_run, [spec] * episodes, seeds), total=episodes, desc=desc,
                         disable=not progress))


def generate_dataset(out_dir: str | Path, spec: EpisodeSpec, episodes: int, seed: int,
                     fractions: tuple[float, float, float] = (0.7, 0.15, 0.15),
                     workers: int | None = None, progress: bool = True) -> Path:
    """Write a data set of ``episodes`` episodes to ``out_dir``; returns the directory."""
    out = Path(out_dir)
    for split in SPLITS:
        (out / split).mkdir(parents=True, exist_ok=True)
        for stale in episode_paths(out, split):
            stale.unlink()
    seeds = episode_seeds(seed, episodes)

    def save(i: int, ep: Episode) -> None:
        ep.save(out / split_of(i, episodes, fractions) / f"ep_{i:05d}.npz")

    workers = _workers(workers, episodes)
    bar = tqdm(total=episodes, desc=f"scenario {spec.scenario}", disable=not progress)
    if workers <= 1:
        for i, s in enumerate(seeds):
            save(i, _run(spec, s))
            bar.update()
    else:
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            for i, ep in enumerate(pool.map(_run, [spec] * episodes, seeds)):
                save(i, ep)
                bar.update()
    bar.close()
    manifest = {"spec": spec.__dict__, "episodes": episodes, "seed": seed,
                "fractions": list(fractions), "episode_seeds": seeds}
    (out / "dataset.json").write_text(json.dumps(manifest, indent=2))
    return out


def _workers(workers: int | None, episodes: int) -> int:
    if workers is None:
        workers = min(2, os.cpu_count() or 1)
    return max(1, min(workers, episodes))


def episode_stats(episodes: list[Episode]) -> dict[str, Any]:
    """Summary figures of a list of episodes (see docs/dataset.md)."""
    frames = sum(ep.num_frames for ep in episodes)
    labels = np.zeros(NUM_ACTIONS, dtype=np.int64)
    vis_sum = seen_sum = robot_frames = nodes_sum = graphs = walk = 0.0
    per_robot: dict[str, list[float]] = {}
    for ep in episodes:
        labels += np.bincount(ep.truth_label.ravel().astype(np.int64), minlength=NUM_ACTIONS)
        vis_sum += float(ep.visibility.sum())
        seen = ep.human_seen()                                   # (R, T, H)
        seen_sum += float(seen.sum())
        R, T, H = seen.shape
        robot_frames += R * T * H
        walk += float(ep.truth_walking.sum())
        objects = ep.det_cls > 0
        counts = np.zeros((R, T), dtype=np.int64)
        np.add.at(counts, (ep.det_rf[objects, 0], ep.det_rf[objects, 1]), 1)
        # A graph is built for each detected human: the human plus every detected object.
        nodes_sum += float(((1 + counts)[:, :, None] * seen).sum())
        graphs += float(seen.sum())
        for r, name in enumerate(ep.robots):
            per_robot.setdefault(name, []).append(float(seen[r].mean()))
    n_vis = sum(ep.visibility.size for ep in episodes)
    return {
        "episodes": len(episodes),
        "robots": max((len(ep.robots) for ep in episodes), default=0),
        "humans": max((len(ep.humans) for ep in episodes), default=0),
        "scenarios": sorted({int(ep.meta["scenario"]) for ep in episodes}),
        "frames": int(frames),
        "label_counts": labels.tolist(),
        "walking_share": walk / max(1.0, float(sum(ep.truth_walking.size for ep in episodes))),
        "mean_visibility": vis_sum / max(1, n_vis),
        "human_detection_rate": seen_sum / max(1.0, robot_frames),
        "mean_nodes": nodes_sum / max(1.0, graphs),
        "per_robot_detection_rate": {k: float(np.mean(v)) for k, v in per_robot.items()},
    }


def dataset_stats(root: str | Path) -> dict[str, Any]:
    root = Path(root)
    paths = [p for split in SPLITS for p in episode_paths(root, split)]
    if not paths:
        raise FileNotFoundError(f"{root}: no episodes under train/, val/ or test/")
    stats = episode_stats([Episode.load(p) for p in paths])
    stats["splits"] = {s: len(episode_paths(root, s)) for s in SPLITS}
    return stats
