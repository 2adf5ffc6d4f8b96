"""Micro-benchmarks of a robot's per-frame work (library side; ``swarm bench`` prints them).

``frame_compute`` times, for one robot and one human, the four steps of a frame: build the star
graph, run the GCN (+ GNN head), run the collective GRU over the window, run the consensus over
n votes. Each step is timed separately over many repetitions; the total is timed end to end.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from swarm.consensus import SimpleVote, consensus
from swarm.extractors import get_extractor
from swarm.graph import build_graphs
from swarm.nn.numpy_forward import NumpyGCN, NumpyWindowGRU, softmax
from swarm.observation import FrameObservation

if TYPE_CHECKING:  # the bank itself holds torch tensors: its module imports torch
    from swarm.bundle import ModelBank


def percentiles_us(samples_s: list[float]) -> dict[str, float]:
    """p50 / p99 / mean of durations given in seconds, in microseconds."""
    a = np.asarray(samples_s, dtype=np.float64) * 1e6
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "mean": float(a.mean()), "n": len(a)}


def time_calls(fn: Callable[[], object], iters: int, warmup: int = 20) -> list[float]:
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(iters):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def frame_compute(bank: ModelBank, observations: list[FrameObservation], human: int,
                  iters: int = 500, robots: int = 4) -> dict[str, object]:
    """Per-frame compute of one robot for one human, in microseconds.

    ``observations`` are frames of one robot that see ``human``; they are cycled through.
    Returns {"p50", "p99", "mean", "n", "stages": {graph, gcn, gru, consensus}}.
    """
    if not observations:
        raise ValueError("frame_compute needs at least one observation that sees the human")
    bank.eval()
    c = bank.config
    ext = get_extractor(c.extractor)
    n = min(max(robots, 2), c.n_max)
    model = bank.collective_for(n)
    rng = np.random.default_rng(0)
    votes = [SimpleVote(int(rng.integers(4)), float(rng.random()), float(rng.random()))
             for _ in range(robots)]
    state = {"i": 0}

    def obs() -> FrameObservation:
        state["i"] = (state["i"] + 1) % len(observations)
        return observations[state["i"]]

    def graph() -> object:
        return build_graphs(obs(), ext, c.edge_decay_m)[human]

    g = graph()
    # The robot's per-frame path runs the models in NumPy (swarm.nn.numpy_forward).
    np_gcn = NumpyGCN(bank.gcn, bank.gnn_head)
    np_gru = NumpyWindowGRU(model)
    window = np.zeros((c.frames, model.in_dim), np.float32)

    def gcn() -> object:
        return np_gcn([g])

    def gru() -> object:
        return np_gru(window)

    def vote() -> object:
        return consensus(votes, c.w_v, c.w_c)

    def total() -> object:
        gg = build_graphs(obs(), ext, c.edge_decay_m)[human]
        e, logits = np_gcn([gg])
        softmax(logits)
        window[-1, :c.embed_dim] = e[0]
        out = np_gru(window)
        softmax(out[0])
        return consensus(votes, c.w_v, c.w_c)

    stages = {name: percentiles_us(time_calls(fn, iters))
              for name, fn in (("graph", graph), ("gcn", gcn), ("gru", gru),
                               ("consensus", vote))}
    res: dict[str, object] = percentiles_us(time_calls(total, iters))
    res["stages"] = stages
    res["mode"] = f"collective-{n}"
    # The NumPy forward's BLAS threads (the swarm command sets one; see numpy_forward).
    res["blas_threads"] = os.environ.get("OPENBLAS_NUM_THREADS", "default")
    return res


def synthetic_observations(count: int = 32, objects: int = 9, seed: int = 0
                           ) -> list[FrameObservation]:
    """Frames with one human (id 1) and ``objects`` random boxes below the horizon, for when
    no simulator is at hand: the cost of a frame depends on the node count, not the scene."""
    from swarm.classes import NUM_KEYPOINTS
    from swarm.observation import CameraModel

    rng = np.random.default_rng(seed)
    cam = CameraModel(268.5, 268.5, 320.0, 240.0, 640, 480, 1.1, 16.0)
    out = []
    for f in range(count):
        m = 1 + objects
        x1 = rng.uniform(0, 560, m)
        y1 = rng.uniform(150, 300, m)
        boxes = np.stack([x1, y1, x1 + rng.uniform(20, 80, m), y1 + rng.uniform(30, 170, m)], 1)
        cls = np.concatenate([[0], rng.integers(1, 11, objects)]).astype(np.int64)
        kp = np.zeros((NUM_KEYPOINTS, 3), np.float32)
        kp[:, 0] = rng.uniform(boxes[0, 0], boxes[0, 2], NUM_KEYPOINTS)
        kp[:, 1] = rng.uniform(boxes[0, 1], boxes[0, 3], NUM_KEYPOINTS)
        kp[:, 2] = 0.9
        out.append(FrameObservation(
            robot="r1", frame=f, t_s=f / 10, pose=np.array([1.0, 2.0, 0.3], np.float32),
            camera=cam, classes=cls, boxes_px=boxes.astype(np.float32),
            confs=rng.uniform(0.5, 0.95, m).astype(np.float32),
            tracks=np.concatenate([[1], -np.ones(objects)]).astype(np.int64),
            colors=rng.uniform(0, 1, (m, 3)).astype(np.float32), keypoints={1: kp},
            visibility=0.5))
    return out


def tracking_compute(frames: list[list[FrameObservation]], repeats: int = 3,
                     naming: str = "replica") -> dict[str, object]:
    """Per-robot-frame cost of tracking and fleet ids (by ``naming``), in microseconds.

    ``frames[k]`` holds every robot's anonymous observation of frame k. The sequence is
    replayed ``repeats`` times, each from fresh state, as the peers would run it: every robot
    processes its frame (floor placement, tracker, fleet ids), then every report reaches every
    other robot for its next frame. Each robot-frame's ``process`` + ``receive`` is one sample.
    ``cpu_us_mean``: the samples' mean in CPU time of this thread, which other jobs on the
    machine disturb much less than the wall-clock percentiles.
    """
    from swarm.tracking import RobotIdentity

    if not frames or not frames[0]:
        raise ValueError("tracking_compute needs frames with at least one robot")
    samples: list[float] = []
    cpu = 0.0
    persons: list[int] = []
    for _ in range(repeats):
        ident = {o.robot: RobotIdentity(o.robot, naming=naming) for o in frames[0]}
        for obs_k in frames:
            reports = []
            out = []
            c0 = time.thread_time()
            for o in obs_k:
                t0 = time.perf_counter()
                idf = ident[o.robot].process(o)
                out.append(time.perf_counter() - t0)
                reports.extend(idf.reports)
                persons.append(len(idf.rows))
            for i, o in enumerate(obs_k):
                t0 = time.perf_counter()
                ident[o.robot].receive(reports)
                out[i] += time.perf_counter() - t0
            cpu += time.thread_time() - c0
            samples.extend(out)
    res: dict[str, object] = percentiles_us(samples)
    res["cpu_us_mean"] = cpu * 1e6 / len(samples)
    res["robots"] = len(frames[0])
    res["naming"] = naming
    res["persons_per_frame"] = float(np.mean(persons))
    return res
