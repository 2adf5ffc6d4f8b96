r"""Star graphs of one robot's frame: one graph per detected human, centred on that human.

For a :class:`~swarm.observation.FrameObservation` with K detected humans, :func:`build_graphs`
returns K independent graphs. Graph k has node 0 = human k and nodes 1..N-1 = every detected
object of interest (classes 1..10); other persons are not part of it. Every object is joined to
the human by an undirected edge whose weight decays with their floor-plane distance
:math:`d_{0i}` (metres, see :mod:`swarm.geometry`):

.. math::
    A_{0i} = A_{i0} = \exp(-d_{0i} / \lambda), \qquad \lambda = 3\,\text{m}.

Distances on the floor rather than in pixels do not depend on which robot looks, so the
embeddings of different robots live in one space and their mean is meaningful.

Many graphs of different sizes collate into one block-diagonal :class:`GraphBatch`, which a GCN
processes in a single sparse product.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from swarm.classes import NUM_CLASSES, ObjectClass
from swarm.extractors import get_extractor
from swarm.features import NodeFeatureExtractor
from swarm.geometry import floor_from_boxes
from swarm.nn.adjacency import normalized_adjacency
from swarm.observation import FrameObservation

if TYPE_CHECKING:  # batches are for training and offline evaluation; a peer never imports torch
    import torch

# Length scale of the edge weight exp(-d / lambda): objects within a station's footprint
# (1-3 m) weigh ~0.4-0.7, objects across the hall (> 10 m) almost nothing.
EDGE_DECAY_M = 3.0


@dataclass
class Graph:
    """One human's star graph in one robot's frame.

    x (N, F) float32 node features (node 0 = the human), edge_index (2, E) int64 with both
    directions of each human-object edge, edge_weight (E,) float32, distance_m (N,) float32
    floor distance of each node to the human (0 for the human).
    """

    x: np.ndarray
    edge_index: np.ndarray
    edge_weight: np.ndarray
    distance_m: np.ndarray
    human: int
    robot: str
    frame: int
    center: int = 0
    # World floor position (x, y) of the human as this robot estimates it, metres.
    human_xy_m: tuple[float, float] = (0.0, 0.0)

    @property
    def num_nodes(self) -> int:
        return int(self.x.shape[0])


@dataclass
class GraphBatch:
    """G graphs stacked block-diagonally.

    x (sum N, F) float32, adj sparse COO (sum N, sum N) normalised adjacency
    :math:`\\tilde{D}^{-1/2}(A+I)\\tilde{D}^{-1/2}`, center (G,) int64 index of each graph's
    human node in x, ptr (G+1,) int64 node offsets.
    """

    x: torch.Tensor
    adj: torch.Tensor
    center: torch.Tensor
    ptr: torch.Tensor

    @property
    def num_graphs(self) -> int:
        return int(self.center.shape[0])


def build_graphs(obs: FrameObservation, extractor: NodeFeatureExtractor | None = None,
                 edge_decay_m: float = EDGE_DECAY_M) -> dict[int, Graph]:
    """One star graph per human detected in ``obs``, keyed by human id.

    If the detector reports the same human id twice, the more confident box is used.
    """
    extractor = extractor or get_extractor("simple")
    cls = obs.classes
    humans_idx = np.flatnonzero(cls == ObjectClass.HUMAN)
    if len(humans_idx) == 0:
        return {}
    objects = np.flatnonzero((cls >= 1) & (cls < NUM_CLASSES))
    best: dict[int, int] = {}
    for i in humans_idx:
        h = int(obs.tracks[i])
        if h not in best or obs.confs[i] > obs.confs[best[h]]:
            best[h] = int(i)
    # Place every detection once; each graph reuses the rows it needs.
    floor_all = floor_from_boxes(obs.boxes_px, cls, obs.camera, obs.pose)
    graphs: dict[int, Graph] = {}
    n_obj = len(objects)
    e_src = np.concatenate([np.zeros(n_obj, np.int64), np.arange(1, n_obj + 1)])
    e_dst = np.concatenate([np.arange(1, n_obj + 1), np.zeros(n_obj, np.int64)])
    edge_index = np.stack([e_src, e_dst])
    for h in sorted(best):
        nodes = np.concatenate([[best[h]], objects]).astype(np.int64)
        floor = _take(floor_all, nodes)
        dist = np.hypot(floor.world_x_m - floor.world_x_m[0], floor.world_y_m - floor.world_y_m[0])
        w = np.exp(-dist[1:] / edge_decay_m).astype(np.float32)
        graphs[h] = Graph(
            x=extractor(obs, nodes, floor),
            edge_index=edge_index.copy(),
            edge_weight=np.concatenate([w, w]),
            distance_m=dist.astype(np.float32),
            human=h, robot=obs.robot, frame=obs.frame,
            human_xy_m=(float(floor.world_x_m[0]), float(floor.world_y_m[0])),
        )
    return graphs


def _take(floor, idx: np.ndarray):
    return type(floor)(*(getattr(floor, f)[idx] for f in floor.__dataclass_fields__))


def collate(graphs: Sequence[Graph]) -> GraphBatch:
    """Stack graphs of any sizes into one block-diagonal :class:`GraphBatch`."""
    if not graphs:
        raise ValueError("collate needs at least one graph")
    sizes = np.array([g.num_nodes for g in graphs], dtype=np.int64)
    ptr = np.concatenate([[0], np.cumsum(sizes)])
    x = np.concatenate([g.x for g in graphs]).astype(np.float32)
    ei = np.concatenate([g.edge_index + ptr[i] for i, g in enumerate(graphs)], axis=1)
    ew = np.concatenate([g.edge_weight for g in graphs]).astype(np.float32)
    center = ptr[:-1] + np.array([g.center for g in graphs], dtype=np.int64)
    n = int(ptr[-1])
    import torch

    adj = normalized_adjacency(torch.from_numpy(ei), torch.from_numpy(ew), n)
    return GraphBatch(torch.from_numpy(x), adj, torch.from_numpy(center), torch.from_numpy(ptr))


@dataclass
class PackedGraphs:
    """Many star graphs in flat arrays, for fast batching during training and evaluation.

    x (sum N, F) float32, ptr (G+1,) int64 node offsets (centre = first node of each graph),
    w (sum N,) float32 weight of each node's edge to its centre (unused on centres).
    """

    x: np.ndarray
    ptr: np.ndarray
    w: np.ndarray

    @property
    def num_graphs(self) -> int:
        return len(self.ptr) - 1

    @classmethod
    def from_graphs(cls, graphs: Sequence[Graph]) -> PackedGraphs:
        """Pack star graphs (edges 0<->i only, as :func:`build_graphs` makes them)."""
        if not graphs:
            return cls.empty(0)
        sizes = np.array([g.num_nodes for g in graphs], dtype=np.int64)
        ptr = np.concatenate([[0], np.cumsum(sizes)])
        w = np.zeros(int(ptr[-1]), dtype=np.float32)
        for i, g in enumerate(graphs):
            n_e = g.edge_weight.shape[0] // 2
            w[ptr[i] + 1:ptr[i] + 1 + n_e] = g.edge_weight[:n_e]
        return cls(np.concatenate([g.x for g in graphs]).astype(np.float32), ptr, w)

    @classmethod
    def empty(cls, dim: int) -> PackedGraphs:
        return cls(np.zeros((0, dim), np.float32), np.zeros(1, np.int64), np.zeros(0, np.float32))

    @classmethod
    def concat(cls, parts: Sequence[PackedGraphs]) -> PackedGraphs:
        parts = [p for p in parts if p.num_graphs]
        if not parts:
            return cls.empty(0)
        offs = np.cumsum([0] + [int(p.ptr[-1]) for p in parts[:-1]])
        ptr = np.concatenate([parts[0].ptr[:1]] + [p.ptr[1:] + o for p, o in zip(parts, offs,
                                                                                    strict=True)])
        return cls(np.concatenate([p.x for p in parts]), ptr,
                   np.concatenate([p.w for p in parts]))

    def batch(self, idx: np.ndarray | Sequence[int]) -> GraphBatch:
        """Collate graphs ``idx`` into a :class:`GraphBatch` (same result as :func:`collate`)."""
        idx = np.asarray(idx, dtype=np.int64)
        starts, stops = self.ptr[idx], self.ptr[idx + 1]
        sizes = stops - starts
        new_ptr = np.concatenate([[0], np.cumsum(sizes)])
        n = int(new_ptr[-1])
        # Gather node rows graph by graph without a Python loop.
        rel = np.arange(n) - np.repeat(new_ptr[:-1], sizes)
        src_rows = np.repeat(starts, sizes) + rel
        x = self.x[src_rows]
        w = self.w[src_rows]
        is_leaf = rel > 0
        leaf = np.flatnonzero(is_leaf)
        centre_of = np.repeat(new_ptr[:-1], sizes)[leaf]
        ei = np.stack([np.concatenate([centre_of, leaf]), np.concatenate([leaf, centre_of])])
        ew = np.concatenate([w[leaf], w[leaf]]).astype(np.float32)
        import torch

        adj = normalized_adjacency(torch.from_numpy(ei), torch.from_numpy(ew), n)
        return GraphBatch(torch.from_numpy(np.ascontiguousarray(x)), adj,
                          torch.from_numpy(new_ptr[:-1].copy()), torch.from_numpy(new_ptr))
