"""Episodes turned into arrays the models consume: graphs, keypoints, head fixes, labels.

:func:`tensorize` runs the same graph builder and keypoint normaliser the online pipeline runs
(:mod:`swarm.runtime`), once per (robot, frame, human) of an episode, so that training and the
offline evaluator see exactly what a robot computes live.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.baselines.cvm import head_floor_xy
from swarm.classes import NUM_ACTIONS
from swarm.data.episode import Episode
from swarm.extractors import get_extractor
from swarm.features import NodeFeatureExtractor
from swarm.graph import EDGE_DECAY_M, Graph, PackedGraphs, build_graphs
from swarm.keypoints import KEYPOINT_DIM, observation_keypoints


@dataclass
class EpisodeTensors:
    """One episode, R robots x T frames x H humans.

    graphs: PackedGraphs of every seen (r, t, h), graph_index (R, T, H) int64 into it (-1 where
    the robot did not see the human); seen (R, T, H) bool; kp (R, T, H, 34) float32;
    human_feat (R, T, H, F) float32 the human node's features; head_xy (R, T, H, 2) float64
    world head fix (NaN unseen); vis (R, T) float32; label (T, H) int64; truth_pos (T, H, 2)
    float32 metres and truth_walking (T, H) bool, the simulator's ground truth (training
    targets only); stations (4, 2).
    """

    robots: list[str]
    humans: list[int]
    graphs: PackedGraphs
    graph_index: np.ndarray
    seen: np.ndarray
    kp: np.ndarray
    human_feat: np.ndarray
    head_xy: np.ndarray
    vis: np.ndarray
    label: np.ndarray
    truth_pos: np.ndarray
    truth_walking: np.ndarray
    stations: np.ndarray
    fps: float
    scenario: int

    @property
    def shape(self) -> tuple[int, int, int]:
        R, T, H = self.seen.shape
        return R, T, H


def episode_stations(ep: Episode) -> np.ndarray:
    """(4, 2) float64 work spots of the stations in action order, from the episode meta."""
    st = np.asarray(ep.meta.get("stations", np.zeros((NUM_ACTIONS, 2))), dtype=np.float64)
    if st.shape != (NUM_ACTIONS, 2):
        raise ValueError(f"episode meta 'stations' has shape {st.shape}, expected (4, 2)")
    return st


def tensorize(ep: Episode, extractor: NodeFeatureExtractor | None = None,
              edge_decay_m: float = EDGE_DECAY_M) -> EpisodeTensors:
    """Build every graph, keypoint feature and head fix of ``ep``."""
    extractor = extractor or get_extractor("simple")
    R, T = ep.visibility.shape
    humans = ep.humans
    H = len(humans)
    hidx = {h: i for i, h in enumerate(humans)}
    gi = np.full((R, T, H), -1, dtype=np.int64)
    kp = np.zeros((R, T, H, KEYPOINT_DIM), dtype=np.float32)
    feat = np.zeros((R, T, H, extractor.dim), dtype=np.float32)
    head = np.full((R, T, H, 2), np.nan, dtype=np.float64)
    graphs: list[Graph] = []
    for frame_obs in ep.observations():
        for r, obs in enumerate(frame_obs):
            f = obs.frame
            for h, g in build_graphs(obs, extractor, edge_decay_m).items():
                if h not in hidx:
                    continue
                i = hidx[h]
                gi[r, f, i] = len(graphs)
                graphs.append(g)
                feat[r, f, i] = g.x[0]
                kp[r, f, i] = observation_keypoints(obs, h)
                xy = head_floor_xy(obs, h)
                if xy is not None:
                    head[r, f, i] = xy
    packed = PackedGraphs.from_graphs(graphs) if graphs else PackedGraphs.empty(extractor.dim)
    return EpisodeTensors(
        robots=ep.robots, humans=humans, graphs=packed, graph_index=gi, seen=gi >= 0, kp=kp,
        human_feat=feat, head_xy=head, vis=ep.visibility.astype(np.float32),
        label=ep.truth_label.astype(np.int64), truth_pos=ep.truth_pos.astype(np.float32),
        truth_walking=ep.truth_walking.astype(bool),
        stations=episode_stations(ep), fps=ep.fps, scenario=int(ep.meta.get("scenario", 0)),
    )
