r"""The spatial block: a two-layer graph convolutional network on the star graphs.

One layer computes (Kipf & Welling), for node features :math:`H \in \mathbb{R}^{N \times F}`,
a weighted adjacency :math:`A` (no self-loops) and weights :math:`W \in \mathbb{R}^{F \times F'}`:

.. math::
    H' = \mathrm{ReLU}\big(\tilde{D}^{-1/2} (A + I) \tilde{D}^{-1/2} H W + b\big),
    \qquad \tilde{D}_{ii} = \sum_j (A + I)_{ij},

i.e. per node :math:`h'_i = \mathrm{ReLU}\big(\sum_{j \in \mathcal{N}(i) \cup \{i\}}
\tilde{A}_{ij} / \sqrt{\tilde{D}_{ii}\tilde{D}_{jj}}\, h_j W + b\big)`. By default
(``bias=False``) there is no :math:`b` and a layer is exactly the paper's formula. The
normalised adjacency comes precomputed with the batch (:class:`swarm.graph.GraphBatch`), so
a layer is one dense matmul and one sparse matmul.

Shapes:
  - input: x (sum N, F_in), adj sparse (sum N, sum N)
  - output: (sum N, F_out)

:class:`GCN` stacks two layers and reads out the human (centre) node: (G, 128).
:class:`GNNHead` maps that embedding to the per-frame action logits (G, 4).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from swarm.classes import NUM_ACTIONS
from swarm.graph import GraphBatch


class GCNLayer(nn.Module):
    """One graph convolution :math:`\\mathrm{ReLU}(\\hat{A} H W + b)`.

    Args:
        in_dim: F_in.
        out_dim: F_out.
        bias: add a learnable bias after aggregation.
        activation: apply the ReLU (the paper's :math:`\\sigma`).
    """

    def __init__(self, in_dim: int, out_dim: int, bias: bool = False,
                 activation: bool = True) -> None:
        super().__init__()
        self.in_dim, self.out_dim, self.activation = in_dim, out_dim, activation
        self.weight = nn.Parameter(torch.empty(in_dim, out_dim))
        self.bias = nn.Parameter(torch.empty(out_dim)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Glorot-uniform W, zero b."""
        bound = math.sqrt(6.0 / (self.in_dim + self.out_dim))
        nn.init.uniform_(self.weight, -bound, bound)
        if self.bias is not None:
            nn.init.zeros_(self.bias)

    def forward(self, x: torch.Tensor, adj: torch.Tensor) -> torch.Tensor:
        """x (N, F_in), adj (N, N) normalised adjacency, sparse or dense -> (N, F_out)."""
        h = x @ self.weight
        h = torch.sparse.mm(adj, h) if adj.is_sparse else adj @ h
        if self.bias is not None:
            h = h + self.bias
        return torch.relu(h) if self.activation else h

    def extra_repr(self) -> str:
        return f"{self.in_dim}, {self.out_dim}, bias={self.bias is not None}"


class GCN(nn.Module):
    """Two GCN layers; the embedding of each graph is its centre node's output (G, out_dim).

    Args:
        in_dim: node feature size F.
        hidden_dim: width of the first layer.
        out_dim: embedding size (128 as in the paper).
        dropout: dropout on the hidden node features during training.
        bias: give both layers a bias (off: the paper's formula exactly).
    """

    def __init__(self, in_dim: int, hidden_dim: int = 128, out_dim: int = 128,
                 dropout: float = 0.1, bias: bool = False) -> None:
        super().__init__()
        self.conv1 = GCNLayer(in_dim, hidden_dim, bias=bias)
        self.conv2 = GCNLayer(hidden_dim, out_dim, bias=bias)
        self.dropout = nn.Dropout(dropout)
        self.out_dim = out_dim

    def reset_parameters(self) -> None:
        self.conv1.reset_parameters()
        self.conv2.reset_parameters()

    def forward(self, batch: GraphBatch) -> torch.Tensor:
        """GraphBatch with G graphs -> (G, out_dim) embeddings of the human nodes."""
        h = self.dropout(self.conv1(batch.x, batch.adj))
        h = self.conv2(h, batch.adj)
        return h[batch.center]


class GNNHead(nn.Module):
    """Linear (G, 128) -> (G, 4): the per-frame action logits of the GNN alone."""

    def __init__(self, in_dim: int = 128, num_actions: int = NUM_ACTIONS) -> None:
        super().__init__()
        self.linear = nn.Linear(in_dim, num_actions)

    def reset_parameters(self) -> None:
        self.linear.reset_parameters()

    def forward(self, emb: torch.Tensor) -> torch.Tensor:
        return self.linear(emb)
