"""The simulated workers' true state, frame by frame, for ``swarm eval ceiling``.

The ceiling study (swarm.studies.ceiling) trains a GRU on what a perfect view would give; this
module is the simulator's half: it steps the workers alone (no robots, no cameras;
``World.workers``, the same walks as the episodes of the same seeds) and turns each frame's
state into the study's feature blocks (the table in swarm.studies.ceiling).
"""

from __future__ import annotations

import numpy as np

from sim_bridge.humans import DT_S, HumanState
from sim_bridge.skeleton import Posture
from sim_bridge.world import World
from swarm.features import WORLD_SCALE_M
from swarm.studies.ceiling import Track

POSTURES = list(Posture)


def state_blocks(s: HumanState, work_spots: np.ndarray) -> dict[str, np.ndarray]:
    """The feature blocks of one worker's state (swarm.studies.ceiling's table)."""
    posture = np.zeros(len(POSTURES), np.float32)
    posture[POSTURES.index(s.posture)] = 1.0
    dist = np.linalg.norm(work_spots - s.xy, axis=1)
    return {
        "position": np.concatenate([s.xy / WORLD_SCALE_M, dist / WORLD_SCALE_M]),
        "heading": np.array([np.cos(s.body_yaw), np.sin(s.body_yaw),
                             np.cos(s.head_yaw), np.sin(s.head_yaw)]),
        "motion": np.array([s.speed_mps, float(s.walking)]),
        "posture": posture,
    }


def record_tracks(world: World, seed: int, seconds: float) -> list[Track]:
    """Every worker of the episode ``seed`` of ``world``, stepped without robots or cameras."""
    workers = world.workers(seed)
    spots = np.array([st.work_spot for st in world.layout.stations], dtype=np.float64)
    rows: list[list[dict[str, np.ndarray]]] = [[] for _ in workers]
    labels: list[list[int]] = [[] for _ in workers]
    for t in range(round(seconds / DT_S)):
        if t:
            for w in workers:
                w.step()
        for i, w in enumerate(workers):
            s = w.state()
            rows[i].append(state_blocks(s, spots))
            labels[i].append(s.label)
    return [Track({k: np.stack([r[k] for r in rs]).astype(np.float32) for k in rs[0]},
                  np.asarray(lab, dtype=np.int64)) for rs, lab in zip(rows, labels, strict=True)]


_WORLDS: dict[tuple[int, int], World] = {}


def record(scenario: int, humans: int, seed: int, seconds: float) -> list[Track]:
    """A :class:`swarm.studies.ceiling.TrackSource`: one world per (scenario, humans)."""
    world = _WORLDS.get((scenario, humans))
    if world is None:
        world = _WORLDS[(scenario, humans)] = World(scenario, num_humans=humans)
    return record_tracks(world, seed, seconds)
