"""The per-robot online pipeline: one frame in, embeddings out; peers' embeddings in, a vote out.

Both the offline evaluator's reference loop and the Zenoh peer drive a robot through this class,
so a networked run computes what an in-process run computes. Per frame:

1. ``embed(obs)``: build the star graph of every human the robot sees, run the GCN (one batch)
   and the GNN head; remember the embedding and keypoints in that human's window history.
   Publish ``HumanFrame.embedding`` to the peers.
2. ``decide(human, frame, peer_embeddings)``: record the mean of the peer embeddings that
   arrived for this frame (the history keeps what arrived then), and, if the robot sees the
   human at this frame, run the ego-GRU (no peer embedding) or the collective-GRU for
   n = 1 + k robots (k peer embeddings, n capped at n_max) over the window. Returns the
   :class:`Vote` to publish, or None when the robot does not see the human (it does not vote).
3. The swarm's decision is :func:`swarm.consensus.consensus` over the votes a robot has.

Call ``decide`` for every human known to the swarm in each frame, even unseen ones, so that the
peers' embeddings of frames the robot missed still enter its later windows.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from swarm.extractors import get_extractor
from swarm.graph import build_graphs
from swarm.keypoints import KEYPOINT_DIM, observation_keypoints
from swarm.nn.numpy_forward import NumpyGCN, NumpyWindowGRU, softmax, sub_arrays
from swarm.observation import FrameObservation

if TYPE_CHECKING:  # either bank: the torch one (training, evaluation) or its arrays (a peer)
    from swarm.bank_arrays import ArrayBank
    from swarm.bundle import ModelBank

log = logging.getLogger(__name__)


@dataclass
class HumanFrame:
    """What a robot computed for one human in one frame.

    embedding (128,) float32, keypoints (34,) float32, gnn_probs (4,) float32; visibility is
    the robot's visibility ratio in that frame.
    """

    human: int
    frame: int
    embedding: np.ndarray
    keypoints: np.ndarray
    visibility: float
    gnn_probs: np.ndarray

    @property
    def gnn_pred(self) -> int:
        return int(np.argmax(self.gnn_probs))


@dataclass
class Vote:
    """A robot's prediction for one human at one frame.

    pred: action at frame t; conf: max softmax of the frame-t head; vis: visibility ratio;
    mode: "ego" or "collective-<n>"; probs (4,) float32 frame-t distribution;
    forecast (H,) int64 predicted actions for frames t+1..t+H.
    """

    pred: int
    conf: float
    vis: float
    mode: str
    probs: np.ndarray
    forecast: np.ndarray
    robot: str = ""
    human: int = -1
    frame: int = -1


@dataclass
class _Slot:
    """History of one frame for one human: own features (None if unseen) and the peers' mean."""

    embedding: np.ndarray | None = None
    keypoints: np.ndarray | None = None
    peer_mean: np.ndarray | None = None
    visibility: float = 0.0


# How peers beyond the largest collective model (n_max) enter the mean: "all" of them, or the
# n_max - 1 "best" by visibility x confidence (measured: docs/models.md, swarm eval crowd).
PEER_RULES = ("all", "best")


def mode_name(n_robots: int, n_max: int) -> str:
    """ "ego" for one robot, else "collective-<min(n, n_max)>"."""
    return "ego" if n_robots <= 1 else f"collective-{min(n_robots, n_max)}"


class RobotPerception:
    """Online perception of one robot (see the module docstring)."""

    def __init__(self, bank: ModelBank | ArrayBank, robot: str, peer_rule: str = "all") -> None:
        if peer_rule not in PEER_RULES:
            raise ValueError(f"peer_rule must be one of {PEER_RULES}, got {peer_rule!r}")
        self.peer_rule = peer_rule
        if hasattr(bank, "eval"):
            bank.eval()  # a torch bank: callers that run it beside us expect eval mode
        self.bank = bank
        self.robot = robot
        self.config = bank.config
        self.window = bank.config.window
        self.extractor = get_extractor(bank.config.extractor)
        self._history: dict[int, dict[int, _Slot]] = {}
        # The GCN's and the GRUs' forward in NumPy (swarm.nn.numpy_forward: cheaper than torch
        # calls on one frame's graphs and one window), weights copied from the bank here;
        # the GRUs keyed by robot count, 1 for the ego model. Both banks give their weights as
        # arrays keyed as the torch state_dict.
        w, hf = bank.arrays(), self.config.horizon_frames
        self._gcn_np = NumpyGCN.from_arrays(sub_arrays(w, "gcn."), sub_arrays(w, "gnn_head."))
        self._gru_np = {1: NumpyWindowGRU.from_arrays(sub_arrays(w, "ego."), hf)}
        self._gru_np.update({n: NumpyWindowGRU.from_arrays(sub_arrays(w, f"collective.{n}."), hf)
                             for n in self.config.robot_counts})
        self._latest = -1

    # -- frame in ----------------------------------------------------------------------------

    def embed(self, obs: FrameObservation) -> dict[int, HumanFrame]:
        """Embed every human seen in ``obs``; updates the window history."""
        if obs.robot != self.robot:
            raise ValueError(f"observation of {obs.robot!r} given to robot {self.robot!r}")
        graphs = build_graphs(obs, self.extractor, self.config.edge_decay_m)
        self._advance(obs.frame)
        if not graphs:
            return {}
        humans = sorted(graphs)
        emb_np, logits = self._gcn_np([graphs[h] for h in humans])
        probs = softmax(logits)
        out: dict[int, HumanFrame] = {}
        for i, h in enumerate(humans):
            kp = observation_keypoints(obs, h)
            slot = self._slot(h, obs.frame)
            slot.embedding, slot.keypoints = emb_np[i].copy(), kp
            slot.visibility = float(obs.visibility)
            out[h] = HumanFrame(h, obs.frame, emb_np[i].copy(), kp, float(obs.visibility),
                                probs[i])
        return out

    # -- peers in, vote out ------------------------------------------------------------------

    def record_peers(self, human: int, frame: int, peer_embeddings: Mapping[str, np.ndarray],
                     scores: Mapping[str, float] | None = None) -> int:
        """Store the mean of the peers' embeddings for (human, frame); returns their count.

        With more peers than the largest collective model takes (n_max - 1) and the "best"
        rule, only the n_max - 1 with the highest ``scores`` (visibility x confidence; a peer
        without one scores 0) enter the mean; the "all" rule (default) averages them all."""
        items = [(r, e) for r, e in peer_embeddings.items() if r != self.robot]
        cap = self.config.n_max - 1
        if self.peer_rule == "best" and len(items) > cap:
            sc = scores or {}
            items = sorted(items, key=lambda re: (-float(sc.get(re[0], 0.0)), re[0]))[:cap]
        embs = [np.asarray(e, dtype=np.float32) for _r, e in items]
        for e in embs:
            if e.shape != (self.config.embed_dim,) or not np.all(np.isfinite(e)):
                raise ValueError(f"peer embedding of shape {e.shape} or non-finite")
        self._advance(frame)
        slot = self._slot(human, frame)
        slot.peer_mean = np.mean(np.stack(embs), axis=0).astype(np.float32) if embs else None
        return len(embs)

    def decide(self, human: int, frame: int, peer_embeddings: Mapping[str, np.ndarray],
               scores: Mapping[str, float] | None = None) -> Vote | None:
        """The robot's vote for ``human`` at ``frame``, None if it does not see the human."""
        k = self.record_peers(human, frame, peer_embeddings, scores)
        hist = self._history.get(human, {})
        now = hist.get(frame)
        if now is None or now.embedding is None:
            return None
        n = 1 + k
        mode = mode_name(n, self.config.n_max)
        x = self.window_input(human, frame, collective=n > 1)
        logits = self._gru_np[min(n, self.config.n_max)](x)  # (1 + H, A)
        probs = softmax(logits[0])
        pred = int(np.argmax(probs))  # first maximum, as torch.max: the vote's confidence
        forecast = logits[1:].argmax(-1).astype(np.int64)
        return Vote(pred, float(probs[pred]), now.visibility, mode, probs, forecast,
                    self.robot, human, frame)

    def window_input(self, human: int, frame: int, collective: bool) -> np.ndarray:
        """(F, 162) ego or (F, 290) collective input for the window ending at ``frame``."""
        d, k = self.config.embed_dim, KEYPOINT_DIM
        hist = self._history.get(human, {})
        offsets = self.window.offsets
        # Filled in place: this runs on every vote, on the robot's critical path.
        x = np.zeros((len(offsets), 2 * d + k if collective else d + k), dtype=np.float32)
        for i, off in enumerate(offsets):
            s = hist.get(frame + int(off))
            if s is None:
                continue
            if s.embedding is not None:
                x[i, :d], x[i, d:d + k] = s.embedding, s.keypoints
            if collective and s.peer_mean is not None:
                x[i, d + k:] = s.peer_mean
        return x

    # -- history -----------------------------------------------------------------------------

    def _slot(self, human: int, frame: int) -> _Slot:
        return self._history.setdefault(human, {}).setdefault(frame, _Slot())

    def _advance(self, frame: int) -> None:
        """Forget frames that no window ending at or after ``frame`` can reach."""
        if frame <= self._latest:
            return
        self._latest = frame
        oldest = frame - self.window.span
        for h in list(self._history):
            slots = self._history[h]
            for f in [f for f in slots if f < oldest]:
                del slots[f]
            if not slots:
                del self._history[h]

    def rename(self, renames: Mapping[int, int]) -> None:
        """The fleet renamed humans {old: new}, all at once (an exchange of two names moves
        both windows): each old window history carries on as its new id's, merged into any
        the new id has (own features from the old where the new has none, peers' means
        kept)."""
        moved = [(new, self._history.pop(old, None)) for old, new in renames.items()]
        for new, src in moved:
            if not src:
                continue
            dst = self._history.setdefault(new, {})
            for f, s in src.items():
                d = dst.get(f)
                if d is None:
                    dst[f] = s
                    continue
                if d.embedding is None and s.embedding is not None:
                    d.embedding, d.keypoints, d.visibility = s.embedding, s.keypoints, \
                        s.visibility
                if d.peer_mean is None:
                    d.peer_mean = s.peer_mean

    def reset(self) -> None:
        self._history.clear()
        self._latest = -1
