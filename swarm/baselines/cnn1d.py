r"""1D-CNN baseline: a five-layer 1D convolution over the human node's feature vector, then a GRU.

Per frame the human node's F features (the same attributes the graph uses, without the
objects) are read as a one-channel signal of length F. Five convolutions (kernel 3, padding 1,
ReLU; strides 1, 2, 1, 2, 1 so that the signal shrinks to about F/4) turn it into C channels,
flattened and projected to P:

.. math::
    z_\tau = \mathrm{ReLU}(W_p\, \mathrm{vec}(\mathrm{Conv}^{(5)} \circ \dots \circ
    \mathrm{Conv}^{(1)}(x_\tau)) + b_p) \in \mathbb{R}^P,

and a GRU over the window of :math:`z_\tau` ends in a linear layer to the 4 action logits of
the current frame. Frames where the human is not seen enter as zeros.

Shapes: input (B, F_window, F) -> logits (B, 4).
"""

from __future__ import annotations

import torch
from torch import nn

from swarm.classes import NUM_ACTIONS


class CNN1DGRU(nn.Module):
    """Args: feat_dim F, channels and strides of the five conv layers, proj_dim P, GRU size."""

    def __init__(self, feat_dim: int, channels: tuple[int, ...] = (8, 16, 16, 32, 32),
                 strides: tuple[int, ...] = (1, 2, 1, 2, 1), proj_dim: int = 64,
                 hidden_dim: int = 64, dropout: float = 0.1,
                 num_actions: int = NUM_ACTIONS) -> None:
        super().__init__()
        if len(channels) != 5 or len(strides) != 5:
            raise ValueError("the baseline has exactly five convolution layers")
        layers: list[nn.Module] = []
        c_in, length = 1, feat_dim
        for c, st in zip(channels, strides, strict=True):
            layers += [nn.Conv1d(c_in, c, kernel_size=3, padding=1, stride=st), nn.ReLU()]
            c_in, length = c, (length - 1) // st + 1
        self.feat_dim = feat_dim
        self.convs = nn.Sequential(*layers)
        self.proj = nn.Linear(c_in * length, proj_dim)
        self.drop = nn.Dropout(dropout)
        self.gru = nn.GRU(proj_dim, hidden_dim, batch_first=True)
        self.head = nn.Linear(hidden_dim, num_actions)

    def reset_parameters(self) -> None:
        for m in self.modules():
            if m is not self and hasattr(m, "reset_parameters"):
                m.reset_parameters()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x (B, T, F) -> logits (B, 4)."""
        B, T, F = x.shape
        z = self.convs(x.reshape(B * T, 1, F)).reshape(B * T, -1)
        z = self.drop(torch.relu(self.proj(z))).reshape(B, T, -1)
        _, h = self.gru(z)
        return self.head(self.drop(h[-1]))
