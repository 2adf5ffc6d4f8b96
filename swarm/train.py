"""Training of a model bank, stage by stage.

1. GCN + GNN head on single frames: cross-entropy on the frame's action, plus auxiliary
   targets read from the embedding by heads that are not shipped: the human's floor position
   and the human node's input features (they keep the geometry in the 128 numbers that the
   GRUs later read motion from), and the direction the human walks in and whether they walk
   (the cues that tell destinations apart right after a worker sets off).
2. Embeddings of every robot-frame with the GCN frozen, then the ego-GRU and one collective-GRU
   per robot count n = 2..n_max on observation windows (:mod:`swarm.peer_sampling` chooses the
   peers), loss = CE(frame t) + ``forecast_weight`` * mean CE(frames t+1..t+H).
3. The 1D-CNN baseline on the human node features; the CVM horizon picked on training data.

Every stage uses Adam and early stopping on the validation split's accuracy at frame t. One seed
drives all of it: numpy Generators and torch's generator are spawned from it per stage.
"""

from __future__ import annotations

import logging
import os
import pickle
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from swarm.baselines.cvm import ConstantVelocityModel, CVMConfig
from swarm.bundle import ModelBank
from swarm.config import BankConfig
from swarm.data.episode import Episode
from swarm.data.tensors import EpisodeTensors, tensorize
from swarm.data.windows import IGNORE_LABEL, WindowSet
from swarm.embedding import embed_episode, embed_packed
from swarm.extractors import get_extractor
from swarm.features import WORLD_SCALE_M, NodeFeatureExtractor
from swarm.graph import PackedGraphs
from swarm.nn.temporal import WindowGRU
from swarm.peer_sampling import fixed_peer_mask, sample_peer_mask
from swarm.training_loop import FitConfig, FitReport, fit

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainConfig:
    seed: int = 0
    # Epoch caps (each stage also stops after patience_epochs without progress). Measured
    # here: validation accuracy peaks within 10-20 GCN epochs, 1-7 GRU epochs and 3-6 1D-CNN
    # epochs; the caps keep the whole run near 15 minutes on 2 cores.
    gcn_epochs: int = 20
    gru_epochs: int = 12
    cnn_epochs: int = 8
    gcn_batch_graphs: int = 512
    gru_batch_windows: int = 512
    lr: float = 3e-3
    weight_decay: float = 1e-5
    patience_epochs: int = 3
    # Weight of the auxiliary position regression in stage 1 (0 disables it).
    gcn_aux_pos_weight: float = 0.5
    # Weight of reconstructing the human node's input features from the embedding: keeps in
    # the embedding what the GRUs need but the per-frame label does not (viewing ray, range).
    gcn_aux_recon_weight: float = 0.5
    # Weight of two ground-truth motion targets of stage 1: the unit vector of the direction
    # the human walks in (squared error, on walking frames only) and the walking flag (binary
    # CE). `swarm eval ceiling` shows heading and motion are what separate destinations once
    # position is known; with 1.0 the bank gained 0.4-0.7 points of collective_t in every
    # scenario over 0 (docs/models.md section 6). 0 disables them.
    gcn_aux_motion_weight: float = 1.0
    # Weight of the forecast frames' mean CE relative to frame t's.
    forecast_weight: float = 1.0
    # Packet loss seen in training: per-window peer drop probability ~ U(0, peer_drop_max).
    peer_drop_max: float = 0.4
    # Chance that a robot not seeing the human at t still contributes on past frames.
    peer_extra_prob: float = 0.5
    # Start collective-2 from the ego-GRU and each collective-n from collective-(n-1), peer
    # columns at zero (False, the default: each from its own seeded initialisation).
    # Measured with `swarm eval scenarios --seed 1000 --episodes 30`: on the previous bank's
    # data (40 episodes per scenario) warm starts give collective_t 93.5 / 88.5 / 87.4 in
    # scenarios 1-3, fresh starts 93.8 / 88.3 / 87.1 (a wash); on 24 episodes of scenario 3
    # (the size of a study's on-demand bank) warm-started collectives stayed at the ego
    # solution (83.2, ego 83.5; fresh 84.5), and a 10-frame window lost to a 3-frame one.
    collective_warm_start: bool = False
    # Caps the steps per epoch so that a large data set costs bounded time per epoch.
    max_steps_per_epoch: int | None = 200
    # Wall-clock budget of all stages together, seconds (None: no cap), shared out by
    # STAGE_SHARES; the GRUs get most of it because they gain the most from more epochs.
    # Off by default: a wall-clock cap makes the result depend on the machine's load, and the
    # same seed must give the same bank.
    budget_s: float | None = None
    # Flush subnormal floats to zero while training (torch.set_flush_denormal; switched off
    # again when train_bank returns, as it is the thread's FPU mode, NumPy's included). Weight
    # decay drives the weights and Adam moments of unused inputs towards zero; once they are
    # subnormal every step slows down: the 1D-CNN's epochs went from 33 s to 136 s in one run.
    flush_denormal: bool = True
    progress: bool = True

    def __post_init__(self) -> None:
        if min(self.gcn_epochs, self.gru_epochs, self.cnn_epochs) < 1:
            raise ValueError("epochs must be >= 1")
        if not 0.0 <= self.peer_drop_max < 1.0 or not 0.0 <= self.peer_extra_prob <= 1.0:
            raise ValueError("peer_drop_max must be in [0, 1), peer_extra_prob in [0, 1]")
        if min(self.forecast_weight, self.gcn_aux_pos_weight, self.gcn_aux_recon_weight,
               self.gcn_aux_motion_weight) < 0:
            raise ValueError("loss weights must be >= 0")

    def fit_config(self, epochs: int, batch: int, desc: str, share: float) -> FitConfig:
        budget = None if self.budget_s is None else self.budget_s * share
        return FitConfig(epochs=epochs, batch_size=batch, lr=self.lr,
                         weight_decay=self.weight_decay, patience_epochs=self.patience_epochs,
                         max_steps_per_epoch=self.max_steps_per_epoch,
                         time_budget_s=budget, progress=self.progress, desc=desc)


# Share of TrainConfig.budget_s per stage; "collective" is split evenly over n = 2..n_max.
STAGE_SHARES: dict[str, float] = {"gcn": 0.10, "ego": 0.26, "collective": 0.50, "cnn1d": 0.14}


@dataclass
class Prepared:
    """Tensorised episodes of one split with their frozen-GCN embeddings (after stage 1)."""

    tensors: list[EpisodeTensors]
    windows: WindowSet | None = None


def _rng(seed: int, stage: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, stage]))


def _torch_seed(seed: int, stage: int) -> None:
    torch.manual_seed(int(np.random.SeedSequence([seed, stage, 1]).generate_state(1)[0]))


def prepare(episodes: Sequence[Episode], config: BankConfig,
            workers: int | None = 1) -> list[EpisodeTensors]:
    """Graphs and features of every episode, in ``workers`` processes (None: up to 2).

    The result does not depend on ``workers``. An extractor that cannot be sent to another
    process (say, one defined in a notebook) is run in this one.
    """
    extractor = get_extractor(config.extractor)
    workers = min(2, os.cpu_count() or 1) if workers is None else workers
    workers = max(1, min(workers, len(episodes) // 4))
    if workers > 1:
        try:
            pickle.dumps(extractor)
        except (pickle.PicklingError, AttributeError, TypeError):
            log.info("extractor %r cannot go to worker processes; building graphs in this one",
                     config.extractor)
            workers = 1
    if workers == 1:
        return [tensorize(ep, extractor, config.edge_decay_m) for ep in episodes]
    # The extractor goes to each worker once, when it starts, not with every episode.
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                             initializer=_init_worker,
                             initargs=(extractor, config.edge_decay_m)) as pool:
        return list(pool.map(_tensorize, episodes, chunksize=4))


_WORKER_ARGS: tuple[NodeFeatureExtractor, float] | None = None


def _init_worker(extractor: NodeFeatureExtractor, edge_decay_m: float) -> None:
    global _WORKER_ARGS
    _WORKER_ARGS = (extractor, edge_decay_m)


def _tensorize(ep: Episode) -> EpisodeTensors:
    # Module-level, so that a spawned worker process can find it.
    assert _WORKER_ARGS is not None, "_init_worker runs first in every worker"
    return tensorize(ep, *_WORKER_ARGS)


# -- stage 1: GCN ----------------------------------------------------------------------------

# Walking slower than this (metres between the frames either side) gives no direction target.
MIN_MOTION_M = 0.05


def motion_targets(truth_pos: np.ndarray, truth_walking: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Walking direction (T, H, 2) unit vectors and where it is defined (T, H) bool.

    The direction at frame t is that of p[t+1] - p[t-1] (one-sided at the episode's ends),
    defined on walking frames that move at least ``MIN_MOTION_M``.
    """
    p = truth_pos.astype(np.float32)
    d = np.zeros_like(p)
    if len(p) >= 3:
        d[1:-1] = p[2:] - p[:-2]
        d[0], d[-1] = d[1], d[-2]
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    valid = truth_walking & (n[..., 0] > MIN_MOTION_M)
    return d / np.maximum(n, 1e-6), valid


@dataclass
class GraphTable:
    """Every seen graph of a split with its stage-1 targets, G graphs in graph order.

    labels (G,) int64; pos (G, 2) true floor position / WORLD_SCALE_M; heading (G, 2) walking
    direction, heading_valid (G,) float32 0/1 where it is defined; walking (G,) float32 0/1.
    """

    graphs: PackedGraphs
    labels: np.ndarray
    pos: np.ndarray
    heading: np.ndarray
    heading_valid: np.ndarray
    walking: np.ndarray


def _graph_table(tensors: Sequence[EpisodeTensors]) -> GraphTable:
    packs, labels, pos, heading, valid, walking = [], [], [], [], [], []
    for et in tensors:
        r, t, h = np.nonzero(et.seen)
        order = np.argsort(et.graph_index[r, t, h])
        t, h = t[order], h[order]
        d, v = motion_targets(et.truth_pos, et.truth_walking)
        packs.append(et.graphs)
        labels.append(et.label[t, h])
        pos.append(et.truth_pos[t, h] / WORLD_SCALE_M)
        heading.append(d[t, h])
        valid.append(v[t, h].astype(np.float32))
        walking.append(et.truth_walking[t, h].astype(np.float32))
    c = np.concatenate
    return GraphTable(PackedGraphs.concat(packs), c(labels).astype(np.int64),
                      c(pos).astype(np.float32), c(heading).astype(np.float32), c(valid),
                      c(walking))


def train_gcn(bank: ModelBank, train: Sequence[EpisodeTensors], val: Sequence[EpisodeTensors],
              cfg: TrainConfig) -> FitReport:
    _torch_seed(cfg.seed, 1)
    rng = _rng(cfg.seed, 1)
    tab, tab_va = _graph_table(train), _graph_table(val)
    g_tr, g_va, y_va = tab.graphs, tab_va.graphs, tab_va.labels
    dim = bank.config.embed_dim
    aux = nn.Linear(dim, 2)
    recon = nn.Linear(dim, bank.config.feat_dim)
    modules = [bank.gcn, bank.gnn_head, aux, recon]
    motion = None
    if cfg.gcn_aux_motion_weight > 0:
        motion = nn.Linear(dim, 3)  # walking direction (2) and walking logit (1)
        modules.append(motion)
    y_tr_t, p_tr_t = torch.from_numpy(tab.labels), torch.from_numpy(tab.pos)
    d_tr_t, v_tr_t = torch.from_numpy(tab.heading), torch.from_numpy(tab.heading_valid)
    w_tr_t = torch.from_numpy(tab.walking)
    model = nn.ModuleList(modules)

    def loss_fn(idx: np.ndarray, _rng: np.random.Generator) -> torch.Tensor:
        batch = g_tr.batch(idx)
        emb = bank.gcn(batch)
        loss = F.cross_entropy(bank.gnn_head(emb), y_tr_t[idx])
        if cfg.gcn_aux_pos_weight > 0:
            loss = loss + cfg.gcn_aux_pos_weight * F.mse_loss(aux(emb), p_tr_t[idx])
        if cfg.gcn_aux_recon_weight > 0:
            loss = loss + cfg.gcn_aux_recon_weight * F.mse_loss(recon(emb),
                                                                batch.x[batch.center])
        if motion is not None:
            out, m = motion(emb), v_tr_t[idx]
            sq = ((out[:, :2] - d_tr_t[idx]) ** 2).sum(-1)
            loss = loss + cfg.gcn_aux_motion_weight * (sq * m).sum() / m.sum().clamp(min=1)
            loss = loss + cfg.gcn_aux_motion_weight * F.binary_cross_entropy_with_logits(
                out[:, 2], w_tr_t[idx])
        return loss

    def val_fn() -> float:
        _, logits = embed_packed(bank.gcn, bank.gnn_head, g_va)
        return float(np.mean(logits.argmax(-1) == y_va)) if len(y_va) else 0.0

    log.info("stage 1: GCN on %d graphs (%d val)", len(tab.labels), len(y_va))
    return fit(model, len(tab.labels), loss_fn, val_fn,
               cfg.fit_config(cfg.gcn_epochs, cfg.gcn_batch_graphs, "gcn",
                              STAGE_SHARES["gcn"]), rng)


# -- stage 2: GRUs ---------------------------------------------------------------------------

def build_windows(bank: ModelBank, tensors: Sequence[EpisodeTensors]) -> WindowSet:
    """Frozen-GCN embeddings of every robot-frame, packed for window gathering."""
    embs = [embed_episode(bank.gcn, bank.gnn_head, et)[0] for et in tensors]
    c = bank.config
    return WindowSet.build(embs, [et.kp for et in tensors], [et.human_feat for et in tensors],
                           [et.seen for et in tensors], [et.label for et in tensors],
                           [et.vis for et in tensors], c.window.offsets, c.horizon_frames)


def window_loss(logits: torch.Tensor, y: torch.Tensor, forecast_weight: float) -> torch.Tensor:
    """logits (B, 1+H, A), y (B, 1+H) -> CE(t) + w * mean CE(t+1..t+H)."""
    loss = F.cross_entropy(logits[:, 0], y[:, 0])
    if logits.shape[1] > 1 and forecast_weight > 0 and bool((y[:, 1:] != IGNORE_LABEL).any()):
        loss = loss + forecast_weight * F.cross_entropy(
            logits[:, 1:].reshape(-1, logits.shape[-1]), y[:, 1:].reshape(-1),
            ignore_index=IGNORE_LABEL)
    return loss


@torch.no_grad()
def _accuracy_t(model: nn.Module, x: torch.Tensor, y: np.ndarray, batch: int = 4096) -> float:
    if len(y) == 0:
        return 0.0
    preds = [model(x[a:a + batch])[:, 0].argmax(-1).numpy() for a in range(0, len(y), batch)]
    return float(np.mean(np.concatenate(preds) == y))


def train_ego(bank: ModelBank, tr: WindowSet, va: WindowSet, cfg: TrainConfig) -> FitReport:
    _torch_seed(cfg.seed, 2)
    rng = _rng(cfg.seed, 2)
    tgt, vtgt = tr.targets(), va.targets()
    x_va, y_va = va.ego_input(vtgt), va.labels(vtgt)[:, 0]

    def loss_fn(idx: np.ndarray, _r: np.random.Generator) -> torch.Tensor:
        b = tgt[idx]
        return window_loss(bank.ego(tr.ego_input(b)), torch.from_numpy(tr.labels(b)),
                           cfg.forecast_weight)

    log.info("stage 2: ego-GRU on %d windows (%d val)", len(tgt), len(vtgt))
    return fit(bank.ego, len(tgt), loss_fn, lambda: _accuracy_t(bank.ego, x_va, y_va),
               cfg.fit_config(cfg.gru_epochs, cfg.gru_batch_windows, "ego",
                              STAGE_SHARES["ego"]), rng)


def _collective_targets(ws: WindowSet, n: int) -> tuple[np.ndarray, int]:
    """Targets with >= n - 1 seeing peers at t; falls back to the largest count available."""
    tgt = ws.targets()
    if len(tgt) == 0:
        return tgt, n
    cnt = ws.peers_seen_now(tgt).sum(axis=1)
    need = min(n - 1, int(cnt.max()))
    if need < n - 1:
        log.warning("collective-%d: no window has %d seeing peers; training on %d", n, n - 1,
                    need)
    return tgt[cnt >= max(need, 1)], need + 1


def train_collective(bank: ModelBank, n: int, tr: WindowSet, va: WindowSet,
                     cfg: TrainConfig, warm_start: WindowGRU | None = None) -> FitReport:
    _torch_seed(cfg.seed, 10 + n)
    rng = _rng(cfg.seed, 10 + n)
    model = bank.collective_for(n)
    if warm_start is not None:
        model.init_from(warm_start)
    tgt, n_eff = _collective_targets(tr, n)
    vtgt, vn = _collective_targets(va, n)
    if len(tgt) == 0:
        log.warning("collective-%d: no training windows", n)
        return FitReport()
    frames = len(tr.offsets)
    vmask = fixed_peer_mask(va.peers_seen_now(vtgt), vn, frames, _rng(cfg.seed, 100 + n))
    x_va, y_va = va.collective_input(vtgt, vmask), va.labels(vtgt)[:, 0]
    r_ids = np.arange(tr.r_max)[None, :]

    def loss_fn(idx: np.ndarray, r: np.random.Generator) -> torch.Tensor:
        b = tgt[idx]
        valid = r_ids < tr.shapes[b[:, 0], 0][:, None]
        mask = sample_peer_mask(tr.peers_seen_now(b), valid, b[:, 1], n_eff, frames, r,
                                cfg.peer_extra_prob, cfg.peer_drop_max)
        return window_loss(model(tr.collective_input(b, mask)), torch.from_numpy(tr.labels(b)),
                           cfg.forecast_weight)

    log.info("stage 2: collective-%d on %d windows (%d val)", n, len(tgt), len(vtgt))
    return fit(model, len(tgt), loss_fn, lambda: _accuracy_t(model, x_va, y_va),
               cfg.fit_config(cfg.gru_epochs, cfg.gru_batch_windows, f"collective-{n}",
                              STAGE_SHARES["collective"] / len(bank.config.robot_counts)), rng)


# -- stage 3: baselines ----------------------------------------------------------------------

def train_cnn1d(bank: ModelBank, tr: WindowSet, va: WindowSet, cfg: TrainConfig) -> FitReport:
    _torch_seed(cfg.seed, 3)
    rng = _rng(cfg.seed, 3)
    tgt, vtgt = tr.targets(), va.targets()
    x_va, y_va = va.feat_input(vtgt), va.labels(vtgt)[:, 0]
    y_tr = torch.from_numpy(tr.labels(tgt)[:, 0])

    def loss_fn(idx: np.ndarray, _r: np.random.Generator) -> torch.Tensor:
        return F.cross_entropy(bank.cnn1d(tr.feat_input(tgt[idx])), y_tr[idx])

    @torch.no_grad()
    def val_fn() -> float:
        if len(y_va) == 0:
            return 0.0
        p = [bank.cnn1d(x_va[a:a + 4096]).argmax(-1).numpy() for a in range(0, len(y_va), 4096)]
        return float(np.mean(np.concatenate(p) == y_va))

    log.info("stage 3: 1D-CNN on %d windows", len(tgt))
    return fit(bank.cnn1d, len(tgt), loss_fn, val_fn,
               cfg.fit_config(cfg.cnn_epochs, cfg.gru_batch_windows, "cnn1d",
                              STAGE_SHARES["cnn1d"]), rng)


def fit_cvm(bank: ModelBank, train: Sequence[EpisodeTensors]) -> dict[float, float]:
    """Set the CVM's horizon to the models' forecast horizon (the paper's set-up) and record,
    as ``tuned_horizon_s``, the horizon that scores best on the training episodes: evaluation
    reports that stronger variant too (``cvm_tuned``)."""
    cvm = ConstantVelocityModel(bank.cvm)
    meas, labels, stations = [], [], []
    for et in train:
        R, T, H = et.shape
        meas.append(et.head_xy.transpose(0, 2, 1, 3).reshape(R * H, T, 2))
        labels.append(np.tile(et.label.T, (R, 1)))
        stations.append(et.stations)
    best, scores = cvm.fit_horizon(meas, labels, stations)
    paper = bank.config.horizon_frames / bank.config.fps
    bank.cvm = CVMConfig(**{**asdict(bank.cvm), "horizon_s": paper, "tuned_horizon_s": best})
    log.info("CVM horizon %.1f s, tuned %.1f s (train accuracy %.3f)", paper, best,
             scores[best])
    return scores


# -- all stages ------------------------------------------------------------------------------

def train_bank(train_eps: Sequence[Episode], val_eps: Sequence[Episode],
               config: BankConfig | None = None, cfg: TrainConfig | None = None,
               meta: dict[str, Any] | None = None, workers: int | None = 1) -> ModelBank:
    """Train every model of a bank on ``train_eps``, early-stopping on ``val_eps``.

    ``workers`` processes build the graphs (``prepare``); the bank does not depend on it.
    """
    config = config or BankConfig()
    cfg = cfg or TrainConfig()
    if not train_eps or not val_eps:
        raise ValueError("training needs at least one train and one val episode")
    with _flushing_denormals(cfg.flush_denormal):
        return _train_bank(train_eps, val_eps, config, cfg, meta, workers)


@contextmanager
def _flushing_denormals(enabled: bool) -> Iterator[None]:
    if not enabled:
        yield
        return
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


def _train_bank(train_eps: Sequence[Episode], val_eps: Sequence[Episode], config: BankConfig,
                cfg: TrainConfig, meta: dict[str, Any] | None, workers: int | None
                ) -> ModelBank:
    t0 = time.perf_counter()
    _torch_seed(cfg.seed, 0)
    bank = ModelBank(config, CVMConfig(fps=config.fps))
    tr, va = prepare(train_eps, config, workers), prepare(val_eps, config, workers)
    t_prep = time.perf_counter() - t0
    reports: dict[str, Any] = {}
    reports["gcn"] = train_gcn(bank, tr, va, cfg)
    ws_tr, ws_va = build_windows(bank, tr), build_windows(bank, va)
    reports["ego"] = train_ego(bank, ws_tr, ws_va, cfg)
    # With collective_warm_start each collective model starts from the previous one
    # (collective-2 from the ego model); else from its own seeded initialisation.
    prev: WindowGRU = bank.ego
    for n in config.robot_counts:
        warm = prev if cfg.collective_warm_start else None
        reports[f"collective-{n}"] = train_collective(bank, n, ws_tr, ws_va, cfg, warm)
        prev = bank.collective_for(n)
    reports["cnn1d"] = train_cnn1d(bank, ws_tr, ws_va, cfg)
    cvm_scores = fit_cvm(bank, tr)
    bank.eval()
    bank.meta = {
        **(meta or {}),
        "seed": cfg.seed,
        "train_config": asdict(cfg),
        "train_episodes": len(train_eps),
        "val_episodes": len(val_eps),
        "val_accuracy_t": {k: float(r.best_score) for k, r in reports.items()},
        "epochs": {k: int(r.epochs) for k, r in reports.items()},
        "cvm_train_accuracy": {str(k): float(v) for k, v in cvm_scores.items()},
        "prepare_s": round(t_prep, 1),
        "train_s": round(time.perf_counter() - t0, 1),
    }
    log.info("trained bank in %.0f s", time.perf_counter() - t0)
    return bank
