"""Per-pixel colour model: which kind of surface an 8-bit colour most likely shows.

A look-up table over colours quantised to 5 bits per channel (32^3 bins), fitted by counting,
over many rendered frames under varied light, which semantic label (``render.palette``) each
colour bin showed, and taking the most frequent one: a naive-Bayes colour classifier fitted on
the renderer's ground truth. Bins never seen take the label of the nearest seen bin when one
lies within ``NEAR_BINS`` (a slightly noisy colour still gets its surface), else ``UNKNOWN``:
a colour no surface of the hall has (what heavy noise makes of most pixels) is evidence of
nothing. At detection time the detector sees only the image: one table look-up per pixel.
"""

from __future__ import annotations

import numpy as np

BITS = 5
BINS = 1 << (3 * BITS)
# A bin must have been seen this often before its label is trusted over its neighbours'.
MIN_COUNT = 3
# Unseen bins within this distance (in bins, Euclidean over the three channels) of a seen one
# take its label.
NEAR_BINS = 1.8
UNKNOWN = 255


def colour_bins(image_bgr: np.ndarray) -> np.ndarray:
    """(H, W) int32 bin index of every pixel of a BGR uint8 image."""
    q = image_bgr >> (8 - BITS)
    q = q.astype(np.int32)
    return (q[..., 0] << (2 * BITS)) | (q[..., 1] << BITS) | q[..., 2]


def accumulate(counts: np.ndarray, image_bgr: np.ndarray, labels: np.ndarray) -> None:
    """Add one rendered frame's (colour bin, label) pairs to ``counts`` (BINS, L) in place."""
    idx = colour_bins(image_bgr).ravel().astype(np.int64) * counts.shape[1] + labels.ravel()
    counts.reshape(-1)[:] += np.bincount(idx, minlength=counts.size).astype(counts.dtype)


def fit_lut(counts: np.ndarray) -> np.ndarray:
    """(BINS,) uint8 label per colour bin from label counts (BINS, L)."""
    seen = counts.sum(axis=1) >= MIN_COUNT
    lut = counts.argmax(axis=1).astype(np.uint8)
    if not seen.any():
        raise ValueError("no colour bin was seen often enough to fit the colour model")
    grid = np.stack(np.unravel_index(np.arange(BINS), (1 << BITS,) * 3), axis=-1)
    grid = grid.astype(np.float32)
    ref, ref_lab = grid[seen], lut[seen]
    todo = np.flatnonzero(~seen)
    ref_sq = (ref ** 2).sum(axis=1)
    for start in range(0, len(todo), 2048):
        idx = todo[start:start + 2048]
        g = grid[idx]
        d = ref_sq[None, :] - 2.0 * np.einsum("ic,jc->ij", g, ref)
        near = d.argmin(axis=1)
        dist_sq = d[np.arange(len(idx)), near] + (g ** 2).sum(axis=1)
        lut[idx] = np.where(dist_sq <= NEAR_BINS ** 2, ref_lab[near], UNKNOWN)
    return lut


class ColourModel:
    """Labels every pixel of an image with the fitted look-up table."""

    def __init__(self, lut: np.ndarray) -> None:
        lut = np.asarray(lut, dtype=np.uint8)
        if lut.shape != (BINS,):
            raise ValueError(f"colour look-up table must have shape ({BINS},), got {lut.shape}")
        self.lut = lut

    def label(self, image_bgr: np.ndarray) -> np.ndarray:
        """(H, W) uint8 semantic label of every pixel."""
        return self.lut[colour_bins(image_bgr)]
