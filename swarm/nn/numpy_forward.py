r"""The robot's per-frame forward passes in NumPy: the GCN on one frame's star graphs and a
trained :class:`~swarm.nn.temporal.WindowGRU` on one window.

A robot embeds a handful of graphs of ~10 nodes and votes on one (F, D) window per human and
frame. For inputs this small the cost of a torch call is its dispatch, not its arithmetic:
``nn.GRU`` spends ~190 us on a (1, 10, 290) window, the same maths in NumPy ~120 us, and the
gap is wider on a CPU gone cold between two 10 Hz frames, where with 4 peers and the sim on 2
cores every robot's CPU time is on every robot's critical path (docs/models.md, speed).
Training and offline evaluation keep torch; these classes copy a trained model's weights when
built (retraining the torch model afterwards does not reach them) and compute what it computes
in eval mode (no dropout); tests check them against torch (allclose).

GCN (:mod:`swarm.nn.gcn`): per graph, :math:`H_1 = \mathrm{ReLU}(\hat{A} X W_1 + b_1)` and,
since only the centre node is read out, :math:`e = \mathrm{ReLU}(\hat{A}_{c} H_1 W_2 + b_2)`
with :math:`\hat{A}_c` the centre's row.

GRU, PyTorch's gate layout r, z, n:

.. math::
    r = \sigma(W_{ir} x + b_{ir} + W_{hr} h + b_{hr}), \quad
    z = \sigma(W_{iz} x + b_{iz} + W_{hz} h + b_{hz}),

    n = \tanh(W_{in} x + b_{in} + r \odot (W_{hn} h + b_{hn})), \quad
    h' = (1 - z) \odot n + z \odot h.

NumPy must run one BLAS thread per process here (the ``swarm`` command sets
``OPENBLAS_NUM_THREADS=1`` before NumPy loads): OpenBLAS's worker threads cost more than they
save on these sizes and spin against the other robots' processes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.special import expit

from swarm.graph import Graph
from swarm.nn.adjacency import normalized_adjacency_numpy

if TYPE_CHECKING:  # the torch modules are one source of weights; a peer's arrays are the other
    from swarm.nn.gcn import GCN, GNNHead
    from swarm.nn.temporal import WindowGRU


def _arr(t: Any) -> np.ndarray:
    """float32 C-contiguous copy of a tensor (torch) or an array (a bank read without torch)."""
    if hasattr(t, "detach"):
        t = t.detach().cpu().numpy()
    return np.ascontiguousarray(t, dtype=np.float32)


def module_arrays(module: Any) -> dict[str, np.ndarray]:
    """A torch module's ``state_dict`` as NumPy arrays (the keys the ``from_arrays`` read)."""
    return {k: _arr(v) for k, v in module.state_dict().items()}


def sub_arrays(state: Mapping[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The entries of ``state`` under ``prefix`` (e.g. "collective.3."), prefix removed."""
    return {k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)}


class NumpyGCN:
    """NumPy forward of a trained ``gcn`` and ``head``: graphs -> (embeddings (G, 128),
    GNN logits (G, 4))."""

    def __init__(self, gcn: GCN, head: GNNHead) -> None:
        self._set(module_arrays(gcn), module_arrays(head))

    @classmethod
    def from_arrays(cls, gcn: Mapping[str, np.ndarray],
                    head: Mapping[str, np.ndarray]) -> NumpyGCN:
        """From the GCN's and the head's state (``conv1.weight`` ..., ``linear.weight`` ...)."""
        self = cls.__new__(cls)
        self._set(gcn, head)
        return self

    def _set(self, gcn: Mapping[str, np.ndarray], head: Mapping[str, np.ndarray]) -> None:
        self.w1, self.w2 = _arr(gcn["conv1.weight"]), _arr(gcn["conv2.weight"])
        self.b1 = _arr(gcn["conv1.bias"]) if "conv1.bias" in gcn else None
        self.b2 = _arr(gcn["conv2.bias"]) if "conv2.bias" in gcn else None
        self.w_head = _arr(head["linear.weight"]).T.copy()
        self.b_head = _arr(head["linear.bias"])
        self.in_dim, self.out_dim = self.w1.shape[0], self.w2.shape[1]

    def __call__(self, graphs: list[Graph]) -> tuple[np.ndarray, np.ndarray]:
        emb = np.empty((len(graphs), self.out_dim), np.float32)
        for i, g in enumerate(graphs):
            x = np.asarray(g.x, dtype=np.float32)
            if x.ndim != 2 or x.shape[1] != self.in_dim:
                raise ValueError(f"expected node features (N, {self.in_dim}), got {x.shape}")
            a = normalized_adjacency_numpy(g.edge_index, g.edge_weight, g.num_nodes)
            h = a @ (x @ self.w1)
            if self.b1 is not None:
                h += self.b1
            np.maximum(h, 0.0, out=h)
            e = (a[g.center] @ h) @ self.w2
            if self.b2 is not None:
                e += self.b2
            emb[i] = np.maximum(e, 0.0)
        return emb, emb @ self.w_head + self.b_head


class NumpyWindowGRU:
    """NumPy forward of ``model`` (in eval mode: no dropout): (F, D) -> logits (1 + H, A)."""

    def __init__(self, model: WindowGRU) -> None:
        gru = model.gru
        if gru.bidirectional or not gru.batch_first or gru.proj_size:
            raise ValueError("only unidirectional, batch-first GRUs without projection")
        self._set(module_arrays(model), model.horizon_frames)

    @classmethod
    def from_arrays(cls, state: Mapping[str, np.ndarray], horizon_frames: int) -> NumpyWindowGRU:
        """From a :class:`WindowGRU`'s state (``gru.weight_ih_l0`` ..., ``head.weight`` ...);
        the sizes follow from the shapes (the bank's GRUs: unidirectional, batch-first)."""
        self = cls.__new__(cls)
        self._set(state, horizon_frames)
        return self

    def _set(self, state: Mapping[str, np.ndarray], horizon_frames: int) -> None:
        w_ih0 = state["gru.weight_ih_l0"]
        self.in_dim = int(w_ih0.shape[1])
        self.hidden = int(w_ih0.shape[0]) // 3
        w_head = _arr(state["head.weight"])  # ((1 + H_f) * A, hidden)
        if w_head.shape[0] % (1 + horizon_frames):
            raise ValueError(f"head of {w_head.shape[0]} outputs is no multiple of "
                             f"1 + {horizon_frames} frames")
        self.out_shape = (1 + horizon_frames, w_head.shape[0] // (1 + horizon_frames))
        # Per layer: W_ih^T (D_in, 3H), W_hh^T (H, 3H), b_ih (3H,), b_hh (3H,).
        self.layers = []
        zeros = np.zeros(3 * self.hidden, np.float32)
        k = 0
        while f"gru.weight_ih_l{k}" in state:
            b_ih, b_hh = state.get(f"gru.bias_ih_l{k}"), state.get(f"gru.bias_hh_l{k}")
            self.layers.append((_arr(state[f"gru.weight_ih_l{k}"]).T.copy(),
                                _arr(state[f"gru.weight_hh_l{k}"]).T.copy(),
                                zeros if b_ih is None else _arr(b_ih),
                                zeros if b_hh is None else _arr(b_hh)))
            k += 1
        self.w_out = w_head.T.copy()  # (H, (1 + H_f) * A)
        self.b_out = _arr(state["head.bias"])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """x (F, D) float32 -> logits (1 + horizon, num_actions) float32."""
        x = np.asarray(x, dtype=np.float32)
        if x.ndim != 2 or x.shape[1] != self.in_dim:
            raise ValueError(f"expected a window of shape (F, {self.in_dim}), got {x.shape}")
        H = self.hidden
        seq = x
        h = np.zeros(H, np.float32)
        last = len(self.layers) - 1
        for k, (w_ih, w_hh, b_ih, b_hh) in enumerate(self.layers):
            # The input side of every step at once, with the r and z gates' hidden biases
            # folded in (the n gate's stays inside r * (.)): fewer NumPy calls per step.
            gi = seq @ w_ih + b_ih  # (F, 3H)
            gi[:, :2 * H] += b_hh[:2 * H]
            b_hn = b_hh[2 * H:]
            h = np.zeros(H, np.float32)
            outs = np.empty((seq.shape[0], H), np.float32) if k < last else None
            for t in range(seq.shape[0]):
                gh = h @ w_hh
                rz = expit(gi[t, :2 * H] + gh[:2 * H])
                n = np.tanh(gi[t, 2 * H:] + rz[:H] * (gh[2 * H:] + b_hn))
                h = n + rz[H:] * (h - n)  # (1 - z) n + z h
                if outs is not None:
                    outs[t] = h
            if outs is not None:
                seq = outs
        return (h @ self.w_out + self.b_out).reshape(self.out_shape)


def softmax(logits: np.ndarray) -> np.ndarray:
    """Softmax over the last axis, float32."""
    z = np.exp(logits - logits.max(axis=-1, keepdims=True))
    return (z / z.sum(axis=-1, keepdims=True)).astype(np.float32)
