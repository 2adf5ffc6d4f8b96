r"""Observation windows over many episodes at once, for training and offline evaluation.

Per-(robot, frame, human) vectors of all episodes are stored flat, with one extra all-zero row
(the *sentinel*) standing for "not seen / before the episode / no such robot". A sample is a
target (episode e, robot r, frame t, human h); its window is the F frames
:math:`t + o_1, \dots, t + o_F` (:class:`~swarm.window.WindowConfig`) of every robot of e, as a
(R_max, F) block of flat row indices. The model inputs are then gathers and masked means:

.. math::
    \bar{e}_{\tau} = \frac{\sum_{r' \ne r} m_{r'\tau}\, e_{r'\tau}}
                         {\max(1, \sum_{r' \ne r} m_{r'\tau})},

with :math:`m_{r'\tau}` = 1 where robot :math:`r'` saw the human at frame :math:`\tau` and its
embedding is counted (all of them offline; a random subset when training collective models).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

IGNORE_LABEL = -100


@dataclass
class WindowSet:
    """Flat per-(e, r, f, h) arrays with a sentinel row at the end.

    emb (N+1, D) float32, kp (N+1, 34) float32, feat (N+1, F) float32, seen (N+1,) bool,
    label (L+1,) int64 flat over (e, f, h) with IGNORE_LABEL in the sentinel; shapes (E, 3) of
    (R, T, H); base (E,) and label_base (E,) offsets; vis (V,) flat over (e, r, f).
    """

    emb: np.ndarray
    kp: np.ndarray
    feat: np.ndarray
    seen: np.ndarray
    label: np.ndarray
    shapes: np.ndarray
    base: np.ndarray
    label_base: np.ndarray
    vis: np.ndarray
    vis_base: np.ndarray
    offsets: np.ndarray
    horizon: int

    @property
    def sentinel(self) -> int:
        return self.emb.shape[0] - 1

    @property
    def r_max(self) -> int:
        return int(self.shapes[:, 0].max())

    @classmethod
    def build(cls, embs: Sequence[np.ndarray], kps: Sequence[np.ndarray],
              feats: Sequence[np.ndarray], seens: Sequence[np.ndarray],
              labels: Sequence[np.ndarray], vis: Sequence[np.ndarray], offsets: np.ndarray,
              horizon: int) -> WindowSet:
        """Per-episode arrays: emb (R, T, H, D), kp (R, T, H, 34), feat (R, T, H, F),
        seen (R, T, H), label (T, H), vis (R, T)."""
        shapes = np.array([s.shape for s in seens], dtype=np.int64).reshape(-1, 3)
        sizes = shapes.prod(axis=1)
        base = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        lsizes = shapes[:, 1] * shapes[:, 2]
        label_base = np.concatenate([[0], np.cumsum(lsizes)[:-1]]).astype(np.int64)
        vsizes = shapes[:, 0] * shapes[:, 1]
        vis_base = np.concatenate([[0], np.cumsum(vsizes)[:-1]]).astype(np.int64)

        def flat(arrs: Sequence[np.ndarray], width: int, dtype: type) -> np.ndarray:
            rows = [np.asarray(a, dtype=dtype).reshape(-1, width) for a in arrs]
            rows.append(np.zeros((1, width), dtype=dtype))
            return np.concatenate(rows)

        d = embs[0].shape[-1]
        return cls(
            emb=flat(embs, d, np.float32),
            kp=flat(kps, kps[0].shape[-1], np.float32),
            feat=flat(feats, feats[0].shape[-1], np.float32),
            seen=flat(seens, 1, bool)[:, 0],
            label=np.concatenate([np.asarray(y, np.int64).reshape(-1) for y in labels]
                                 + [np.array([IGNORE_LABEL])]),
            shapes=shapes, base=base, label_base=label_base,
            vis=np.concatenate([np.asarray(v, np.float32).reshape(-1) for v in vis]),
            vis_base=vis_base, offsets=np.asarray(offsets, np.int64), horizon=int(horizon),
        )

    def targets(self) -> np.ndarray:
        """(S, 4) int64 (e, r, t, h) of every seen robot-frame-human: where a robot votes."""
        out = []
        for e, (R, T, H) in enumerate(self.shapes):
            s = self.seen[self.base[e]:self.base[e] + R * T * H].reshape(R, T, H)
            r, t, h = np.nonzero(s)
            out.append(np.stack([np.full_like(r, e), r, t, h], axis=1))
        return np.concatenate(out).astype(np.int64) if out else np.zeros((0, 4), np.int64)

    def rows(self, e: np.ndarray, r: np.ndarray, f: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Flat row of (e, r, f, h), broadcast; the sentinel where r or f is out of range."""
        R, T, H = (self.shapes[e, i] for i in range(3))
        ok = (r < R) & (f >= 0) & (f < T)
        row = self.base[e] + (r * T + np.clip(f, 0, None)) * H + h
        return np.where(ok, row, self.sentinel)

    def window_rows(self, tgt: np.ndarray) -> np.ndarray:
        """tgt (B, 4) -> (B, R_max, F) flat rows of every robot over the window."""
        e, t, h = tgt[:, 0, None, None], tgt[:, 2, None, None], tgt[:, 3, None, None]
        r = np.arange(self.r_max)[None, :, None]
        f = t + self.offsets[None, None, :]
        return self.rows(e, r, f, h)

    def own_rows(self, tgt: np.ndarray) -> np.ndarray:
        """tgt (B, 4) -> (B, F) flat rows of the target robot over the window."""
        f = tgt[:, 2, None] + self.offsets[None, :]
        return self.rows(tgt[:, 0, None], tgt[:, 1, None], f, tgt[:, 3, None])

    def labels(self, tgt: np.ndarray) -> np.ndarray:
        """tgt (B, 4) -> (B, 1 + horizon) labels of frames t..t+H, IGNORE_LABEL past the end."""
        e, t, h = tgt[:, 0, None], tgt[:, 2, None], tgt[:, 3, None]
        T, H = self.shapes[e, 1], self.shapes[e, 2]
        f = t + np.arange(1 + self.horizon)[None, :]
        row = np.where(f < T, self.label_base[e] + f * H + h, len(self.label) - 1)
        return self.label[row]

    def visibility(self, tgt: np.ndarray) -> np.ndarray:
        """tgt (B, 4) -> (B,) visibility ratio of the robot at frame t."""
        T = self.shapes[tgt[:, 0], 1]
        return self.vis[self.vis_base[tgt[:, 0]] + tgt[:, 1] * T + tgt[:, 2]]

    def peers_seen_now(self, tgt: np.ndarray) -> np.ndarray:
        """tgt (B, 4) -> (B, R_max) bool: other robots that see the human at frame t."""
        e, t, h = tgt[:, 0, None], tgt[:, 2, None], tgt[:, 3, None]
        r = np.arange(self.r_max)[None, :]
        s = self.seen[self.rows(e, r, t, h)]
        return s & (r != tgt[:, 1, None])

    # -- model inputs ------------------------------------------------------------------------

    def ego_input(self, tgt: np.ndarray) -> torch.Tensor:
        """(B, F, D + 34): own [embedding | keypoints] over the window, zeros where unseen."""
        own = self.own_rows(tgt)
        return torch.from_numpy(np.concatenate([self.emb[own], self.kp[own]], axis=-1))

    def feat_input(self, tgt: np.ndarray) -> torch.Tensor:
        """(B, F, F_node): own human-node features over the window (1D-CNN input)."""
        return torch.from_numpy(self.feat[self.own_rows(tgt)])

    def peer_mean(self, tgt: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(B, F, D) mean of the peers' embeddings per window frame, zeros where none.

        ``mask`` (B, R_max, F) bool selects which peer contributions count; None counts every
        other robot that saw the human (the offline, loss-free case).
        """
        rows = self.window_rows(tgt)
        m = self.seen[rows] & (np.arange(self.r_max)[None, :, None] != tgt[:, 1, None, None])
        if mask is not None:
            m &= mask
        emb = self.emb[rows] * m[..., None]
        cnt = m.sum(axis=1)
        return (emb.sum(axis=1) / np.maximum(cnt, 1)[..., None]).astype(np.float32)

    def collective_input(self, tgt: np.ndarray, mask: np.ndarray | None = None) -> torch.Tensor:
        """(B, F, 2D + 34): [own embedding | own keypoints | peers' mean embedding]."""
        own = self.own_rows(tgt)
        x = np.concatenate([self.emb[own], self.kp[own], self.peer_mean(tgt, mask)], axis=-1)
        return torch.from_numpy(x)
