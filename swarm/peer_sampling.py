r"""Which peers' embeddings a collective-n training window contains.

A collective model for n robots is used live when exactly n - 1 peer embeddings arrived for the
current frame t. Its training windows imitate that: among the other robots that see the human at
t, a random subset of exactly n - 1 is chosen; robots that do not see the human at t join the
peer set with probability ``extra_prob`` (live, they would still send embeddings for past
frames in which they saw the human). On past window frames every peer contribution is then
lost independently with probability :math:`p \sim U(0, p_{max})`, drawn per window, so that the
models hold up under packet loss. Frame t itself is never dropped: its count defines n.
"""

from __future__ import annotations

import numpy as np


def sample_peer_mask(seen_now: np.ndarray, valid_robot: np.ndarray, self_r: np.ndarray,
                     n: int, frames: int, rng: np.random.Generator, extra_prob: float = 0.5,
                     drop_max: float = 0.4) -> np.ndarray:
    """Random peer mask for collective-n windows.

    Args:
        seen_now: (B, R) bool, other robots that see the human at frame t (self excluded).
        valid_robot: (B, R) bool, robot slot exists in that episode.
        self_r: (B,) int, the window's own robot.
        n: robot count of the model (n - 1 peers at t); every row needs >= n - 1 candidates.
        frames: F, window length; the last frame is t.
    Returns:
        (B, R, F) bool mask of counted peer contributions.
    """
    B, R = seen_now.shape
    k = n - 1
    if np.any(seen_now.sum(axis=1) < k):
        raise ValueError(f"every window needs >= {k} peers that see the human at t")
    score = rng.random((B, R))
    score[~seen_now] = -1.0
    order = np.argsort(-score, axis=1, kind="stable")
    chosen = np.zeros((B, R), dtype=bool)
    np.put_along_axis(chosen, order[:, :k], True, axis=1)
    is_self = np.arange(R)[None, :] == self_r[:, None]
    extra = (~seen_now) & valid_robot & ~is_self & (rng.random((B, R)) < extra_prob)
    members = chosen | extra
    p = rng.random(B) * drop_max
    drop = rng.random((B, R, frames)) < p[:, None, None]
    drop[:, :, -1] = False
    return members[:, :, None] & ~drop


def fixed_peer_mask(seen_now: np.ndarray, n: int, frames: int,
                    rng: np.random.Generator) -> np.ndarray:
    """Validation mask: a random subset of n - 1 seeing peers, every robot else excluded."""
    B, R = seen_now.shape
    score = rng.random((B, R))
    score[~seen_now] = -1.0
    order = np.argsort(-score, axis=1, kind="stable")
    chosen = np.zeros((B, R), dtype=bool)
    np.put_along_axis(chosen, order[:, :n - 1], True, axis=1)
    return np.repeat(chosen[:, :, None], frames, axis=2)
