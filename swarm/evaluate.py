r"""Vectorised offline evaluation of a model bank on episodes (no packet loss).

Per episode every model runs once over all robot-frames in large batches; the result equals
what each robot's :class:`~swarm.runtime.RobotPerception` computes frame by frame when every
peer embedding arrives (tests/swarm/test_runtime_equivalence.py checks it).

Accuracies, pooled over episodes (a robot only votes on frames in which it sees the human):

- ``gnn``: GNN head, per robot-frame that sees the human.
- ``ego_t`` / ``ego_h``: ego-GRU at frame t / over the forecast frames t+1..t+H (pooled over
  every valid (window, k) pair), same robot-frames.
- ``collective_t`` / ``collective_h``: the collective-n model, on the robot-frames where at
  least one peer embedding arrived (the collective mode is active).
- ``vote_t``: the robot's vote in its active mode (collective, else ego), all robot-frames.
- ``consensus``: :func:`swarm.consensus.consensus` over the frame's votes, per (frame, human)
  with at least one vote (without loss every robot holds the same votes).
- ``cvm``, ``cnn1d``: the baselines, per robot-frame that sees the human; ``cvm_tuned`` the
  CVM with the extrapolation horizon that scored best on training data.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from swarm.baselines.cvm import ConstantVelocityModel
from swarm.bundle import ModelBank
from swarm.consensus import SimpleVote, consensus
from swarm.data.episode import Episode
from swarm.data.tensors import EpisodeTensors, tensorize
from swarm.data.windows import WindowSet
from swarm.embedding import embed_episode
from swarm.extractors import get_extractor
from swarm.nn.temporal import confidence

METRICS = ("gnn", "ego_t", "ego_h", "collective_t", "collective_h", "vote_t", "consensus",
           "cvm", "cvm_tuned", "cnn1d")


@dataclass
class EpisodePredictions:
    """Predictions on one episode, R robots x T frames x H humans, -1 where none.

    gnn, vote, cvm, cnn1d (R, T, H); ego, collective (R, T, H, 1 + horizon); conf, vis
    (R, T, H) of the vote; n_robots (R, T, H) robots behind the vote (0 unseen, 1 ego);
    consensus (T, H); label (T, H); seen (R, T, H).
    """

    label: np.ndarray
    seen: np.ndarray
    gnn: np.ndarray
    ego: np.ndarray
    collective: np.ndarray
    n_robots: np.ndarray
    vote: np.ndarray
    conf: np.ndarray
    vis: np.ndarray
    consensus: np.ndarray
    cvm: np.ndarray
    cnn1d: np.ndarray
    scenario: int = 0
    cvm_tuned: np.ndarray | None = None  # None: the bank has no tuned horizon (same as cvm)
    # (R, T, H) confidence of the ego-GRU's frame-t head (0 where the robot does not see);
    # ``conf`` is the vote's, which is the collective model's when peers delivered.
    ego_conf: np.ndarray | None = None


@torch.no_grad()
def _run(model: torch.nn.Module, x: torch.Tensor, batch: int = 4096) -> torch.Tensor:
    return torch.cat([model(x[a:a + batch]) for a in range(0, x.shape[0], batch)])


@torch.no_grad()
def predict_episode(bank: ModelBank, ep: Episode | EpisodeTensors) -> EpisodePredictions:
    """Run every model of ``bank`` over one episode."""
    bank.eval()
    c = bank.config
    et = ep if isinstance(ep, EpisodeTensors) else tensorize(
        ep, get_extractor(c.extractor), c.edge_decay_m)
    R, T, H = et.shape
    Hz = c.horizon_frames
    emb, gnn_logits = embed_episode(bank.gcn, bank.gnn_head, et)
    ws = WindowSet.build([emb], [et.kp], [et.human_feat], [et.seen], [et.label], [et.vis],
                         c.window.offsets, Hz)
    tgt = ws.targets()
    r, t, h = tgt[:, 1], tgt[:, 2], tgt[:, 3]

    def full(tail: tuple[int, ...] = ()) -> np.ndarray:
        return np.full((R, T, H, *tail), -1, dtype=np.int64)

    gnn, ego, coll, cnn, nrob = full(), full((1 + Hz,)), full((1 + Hz,)), full(), full()
    vote, conf = full(), np.zeros((R, T, H), np.float32)
    ego_conf = np.zeros((R, T, H), np.float32)
    gnn[et.seen] = gnn_logits[et.seen].argmax(-1)
    nrob[:] = 0
    if len(tgt):
        ego_logits = _run(bank.ego, ws.ego_input(tgt))
        ego[r, t, h] = ego_logits.argmax(-1).numpy()
        p, cf, _ = confidence(ego_logits[:, 0])
        vote[r, t, h], conf[r, t, h] = p.numpy(), cf.numpy()
        ego_conf[r, t, h] = cf.numpy()
        k = ws.peers_seen_now(tgt).sum(axis=1)
        nrob[r, t, h] = 1 + k
        for n in c.robot_counts:
            sel = np.flatnonzero((np.minimum(1 + k, c.n_max) == n) & (k > 0))
            if len(sel) == 0:
                continue
            lg = _run(bank.collective_for(n), ws.collective_input(tgt[sel]))
            rs, ts, hs = r[sel], t[sel], h[sel]
            coll[rs, ts, hs] = lg.argmax(-1).numpy()
            p, cf, _ = confidence(lg[:, 0])
            vote[rs, ts, hs], conf[rs, ts, hs] = p.numpy(), cf.numpy()
        cnn[r, t, h] = _run(bank.cnn1d, ws.feat_input(tgt)).argmax(-1).numpy()
    vis = np.broadcast_to(et.vis[:, :, None], (R, T, H)).astype(np.float32)
    cons = np.full((T, H), -1, dtype=np.int64)
    for ti, hi in zip(*np.nonzero(et.seen.any(axis=0)), strict=True):
        rs = np.flatnonzero(et.seen[:, ti, hi])
        votes = [SimpleVote(int(vote[j, ti, hi]), float(conf[j, ti, hi]), float(vis[j, ti, hi]))
                 for j in rs]
        cons[ti, hi] = consensus(votes, c.w_v, c.w_c).pred
    cvm_model = ConstantVelocityModel(bank.cvm)
    meas = et.head_xy.transpose(0, 2, 1, 3).reshape(R * H, T, 2)

    tuned = bank.cvm.tuned_horizon_s
    horizons = [bank.cvm.horizon_s] + ([] if tuned is None else [tuned])
    cvms = [np.where(et.seen, pred.reshape(R, H, T).transpose(0, 2, 1), -1)
            for pred in cvm_model.predict_horizons(meas, et.stations, horizons)]
    cvm, cvm_tuned = cvms[0], cvms[-1]
    return EpisodePredictions(et.label, et.seen, gnn, ego, coll, nrob, vote, conf, vis, cons,
                              cvm, cnn, et.scenario, cvm_tuned, ego_conf)


def _future_labels(label: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """label (T, H) -> (T, H, 1 + horizon) label of t + k and its validity."""
    T = label.shape[0]
    f = np.arange(T)[:, None] + np.arange(1 + horizon)[None, :]
    ok = f < T
    y = label[np.clip(f, 0, T - 1)]  # (T, 1+Hz, H)
    return y.transpose(0, 2, 1), np.broadcast_to(ok[:, None, :], y.transpose(0, 2, 1).shape)


def accuracy_counts(p: EpisodePredictions) -> dict[str, tuple[int, int]]:
    """(hits, total) per metric of one episode."""
    out: dict[str, tuple[int, int]] = {}
    y = p.label[None]  # (1, T, H)
    s = p.seen

    def cnt(pred: np.ndarray, mask: np.ndarray, lab: np.ndarray) -> tuple[int, int]:
        return int(np.sum((pred == lab) & mask)), int(np.sum(mask))

    out["gnn"] = cnt(p.gnn, s, y)
    out["ego_t"] = cnt(p.ego[..., 0], s, y)
    out["vote_t"] = cnt(p.vote, s, y)
    coll = s & (p.n_robots >= 2)
    out["collective_t"] = cnt(p.collective[..., 0], coll, y)
    hz = p.ego.shape[-1] - 1
    yf, okf = _future_labels(p.label, hz)
    if hz > 0:
        yk, okk = yf[None, ..., 1:], okf[None, ..., 1:]
        out["ego_h"] = cnt(p.ego[..., 1:], s[..., None] & okk, yk)
        out["collective_h"] = cnt(p.collective[..., 1:], coll[..., None] & okk, yk)
    else:
        out["ego_h"] = out["collective_h"] = (0, 0)
    has = p.consensus >= 0
    out["consensus"] = cnt(p.consensus, has, p.label)
    out["cvm"] = cnt(p.cvm, s & (p.cvm >= 0), y)
    tuned = p.cvm if p.cvm_tuned is None else p.cvm_tuned
    out["cvm_tuned"] = cnt(tuned, s & (tuned >= 0), y)
    out["cnn1d"] = cnt(p.cnn1d, s, y)
    return out


def summarize(preds: Sequence[EpisodePredictions]) -> dict[str, float | int]:
    """Pooled accuracies (fractions; NaN where a metric had no sample) and sample counts."""
    tot: dict[str, list[int]] = {m: [0, 0] for m in METRICS}
    for p in preds:
        for m, (a, b) in accuracy_counts(p).items():
            tot[m][0] += a
            tot[m][1] += b
    out: dict[str, float | int] = {m: (a / b if b else float("nan")) for m, (a, b) in tot.items()}
    out["robot_frames"] = tot["ego_t"][1]
    out["collective_frames"] = tot["collective_t"][1]
    out["consensus_frames"] = tot["consensus"][1]
    return out


def evaluate(bank: ModelBank, episodes: Sequence[Episode | EpisodeTensors]
             ) -> dict[str, float | int]:
    """Accuracies of every model over ``episodes`` (see the module docstring)."""
    return summarize([predict_episode(bank, ep) for ep in episodes])
