r"""The temporal block: GRUs over an observation window of per-frame vectors.

Per frame :math:`\tau` of the window the input is

- ego: :math:`u_\tau = [e_\tau \,|\, k_\tau] \in \mathbb{R}^{128 + 34}`, the robot's own GCN
  embedding of the human and its normalised keypoints;
- collective: :math:`u_\tau = [e_\tau \,|\, k_\tau \,|\, \bar{e}_\tau] \in \mathbb{R}^{290}` with
  :math:`\bar{e}_\tau` the mean of the embeddings the *other* robots sent for frame
  :math:`\tau` (zeros if none arrived).

A frame the robot did not see enters as zeros. The GRU runs over the F window frames and its
last state :math:`h_F` goes through a linear layer to logits for the current frame and each of
the next H frames:

.. math::
    h_\tau = \mathrm{GRU}(u_\tau, h_{\tau-1}), \qquad
    Y = \mathrm{reshape}(W_o\, h_F + b_o) \in \mathbb{R}^{(1 + H) \times 4}.

Shapes: input (B, F, D) -> output (B, 1 + H, 4); row 0 is frame t, row k is frame t + k.
The vote's confidence is :math:`\max_a \mathrm{softmax}(Y_0)_a`.
"""

from __future__ import annotations

import torch
from torch import nn

from swarm.classes import NUM_ACTIONS
from swarm.keypoints import KEYPOINT_DIM

EMBED_DIM = 128
EGO_INPUT_DIM = EMBED_DIM + KEYPOINT_DIM
COLLECTIVE_INPUT_DIM = 2 * EMBED_DIM + KEYPOINT_DIM


class WindowGRU(nn.Module):
    """A GRU over a window with a (1 + horizon)-frame action head.

    Args:
        in_dim: D, per-frame input size.
        hidden_dim: GRU state size.
        horizon_frames: H, how many future frames to forecast.
        num_layers: stacked GRU layers.
        dropout: dropout on the input and on the last state during training.
    """

    def __init__(self, in_dim: int, hidden_dim: int = 128, horizon_frames: int = 10,
                 num_layers: int = 1, dropout: float = 0.1,
                 num_actions: int = NUM_ACTIONS) -> None:
        super().__init__()
        self.in_dim, self.horizon_frames, self.num_actions = in_dim, horizon_frames, num_actions
        self.in_drop = nn.Dropout(dropout)
        self.gru = nn.GRU(in_dim, hidden_dim, num_layers=num_layers, batch_first=True,
                          dropout=dropout if num_layers > 1 else 0.0)
        self.out_drop = nn.Dropout(dropout)
        self.head = nn.Linear(hidden_dim, (1 + horizon_frames) * num_actions)

    def reset_parameters(self) -> None:
        self.gru.reset_parameters()
        self.head.reset_parameters()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x (B, F, D) -> logits (B, 1 + H, num_actions)."""
        if x.shape[-1] != self.in_dim:
            raise ValueError(f"expected input size {self.in_dim}, got {x.shape[-1]}")
        _, h = self.gru(self.in_drop(x))
        y = self.head(self.out_drop(h[-1]))
        return y.view(x.shape[0], 1 + self.horizon_frames, self.num_actions)


    @torch.no_grad()
    def init_from(self, other: WindowGRU) -> None:
        """Copy ``other``'s weights; input columns beyond ``other.in_dim`` start at zero.

        A collective model initialised from the ego model starts out computing exactly the ego
        prediction (the peer block is ignored) and learns from there what the peers add.
        """
        if self.in_dim < other.in_dim:
            raise ValueError("can only widen the input")
        src = other.state_dict()
        for name, p in self.state_dict().items():
            q = src[name]
            if name == "gru.weight_ih_l0":
                p.zero_()
                p[:, :other.in_dim] = q
            else:
                p.copy_(q)


class EgoGRU(WindowGRU):
    """Window GRU on [embedding 128 | keypoints 34] = 162 per frame."""

    def __init__(self, hidden_dim: int = 128, horizon_frames: int = 10, num_layers: int = 1,
                 dropout: float = 0.1, embed_dim: int = EMBED_DIM) -> None:
        super().__init__(embed_dim + KEYPOINT_DIM, hidden_dim, horizon_frames, num_layers,
                         dropout)


class CollectiveGRU(WindowGRU):
    """Window GRU on [embedding | keypoints | mean of peers' embeddings] = 290 per frame.

    One instance per robot count n: ``robots`` records the n it was trained for.
    """

    def __init__(self, robots: int, hidden_dim: int = 128, horizon_frames: int = 10,
                 num_layers: int = 1, dropout: float = 0.1, embed_dim: int = EMBED_DIM) -> None:
        if robots < 2:
            raise ValueError(f"a collective model needs >= 2 robots, got {robots}")
        super().__init__(2 * embed_dim + KEYPOINT_DIM, hidden_dim, horizon_frames, num_layers,
                         dropout)
        self.robots = robots


def confidence(logits_t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Current-frame logits (B, 4) -> (pred (B,), conf (B,), probs (B, 4))."""
    probs = torch.softmax(logits_t, dim=-1)
    conf, pred = probs.max(dim=-1)
    return pred, conf, probs
