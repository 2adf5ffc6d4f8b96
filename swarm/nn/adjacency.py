r"""The symmetrically normalised adjacency of a GCN layer.

Given a weighted, undirected graph as ``edge_index`` (2, E) with both directions listed and
``edge_weight`` (E,), this builds

.. math::
    \hat{A} = \tilde{D}^{-1/2} (A + I) \tilde{D}^{-1/2}, \qquad
    \tilde{D}_{ii} = \sum_j (A + I)_{ij} = 1 + \sum_j A_{ij},

as a sparse COO tensor of shape (N, N): entry
:math:`\hat{A}_{ij} = \tilde{A}_{ij} / \sqrt{\tilde{D}_{ii} \tilde{D}_{jj}}`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # torch only for training and offline evaluation; the peer runs without it
    import torch


def normalized_adjacency(edge_index: torch.Tensor, edge_weight: torch.Tensor | None,
                         num_nodes: int) -> torch.Tensor:
    """Sparse (num_nodes, num_nodes) :math:`\\hat{A}`; ``edge_weight`` None means all ones."""
    import torch

    edge_index = edge_index.to(torch.long)
    if edge_weight is None:
        edge_weight = torch.ones(edge_index.shape[1], dtype=torch.float32)
    loops = torch.arange(num_nodes, dtype=torch.long)
    row = torch.cat([edge_index[0], loops])
    col = torch.cat([edge_index[1], loops])
    w = torch.cat([edge_weight.to(torch.float32), torch.ones(num_nodes, dtype=torch.float32)])
    deg = torch.zeros(num_nodes, dtype=torch.float32).index_add_(0, row, w)
    inv_sqrt = deg.clamp_min(1e-12).rsqrt()
    norm = inv_sqrt[row] * w * inv_sqrt[col]
    adj = torch.sparse_coo_tensor(torch.stack([row, col]), norm, (num_nodes, num_nodes),
                                  check_invariants=False)
    return adj.coalesce()


def dense_normalized_adjacency(adj: torch.Tensor) -> torch.Tensor:
    """Dense twin of :func:`normalized_adjacency` for a dense (N, N) weighted A (tests, docs)."""
    import torch

    a = adj.to(torch.float32) + torch.eye(adj.shape[0])
    inv_sqrt = a.sum(dim=1).rsqrt()
    return inv_sqrt[:, None] * a * inv_sqrt[None, :]


def normalized_adjacency_numpy(edge_index: np.ndarray, edge_weight: np.ndarray,
                               num_nodes: int) -> np.ndarray:
    """Dense (num_nodes, num_nodes) float32 :math:`\\hat{A}` in NumPy, from the same
    ``edge_index`` (2, E) / ``edge_weight`` (E,) as :func:`normalized_adjacency` (duplicate
    edges add up, as there): for the few small graphs of one robot's frame."""
    a = np.eye(num_nodes, dtype=np.float32)
    np.add.at(a, (edge_index[0], edge_index[1]), np.asarray(edge_weight, np.float32))
    inv_sqrt = 1.0 / np.sqrt(np.maximum(a.sum(axis=1), 1e-12))
    return (inv_sqrt[:, None] * a * inv_sqrt[None, :]).astype(np.float32)
