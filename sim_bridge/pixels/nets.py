"""The two small networks of the pixel detector, run in NumPy (no torch at detection time).

* an MLP that classifies object candidates from their features (``components.py``);
* a keypoint CNN that reads a worker's crop (clothing, skin and hair masks and luminance,
  32 x 32) and returns the 17 COCO keypoints in crop coordinates with a visibility logit each.

Both are trained in ``sim_bridge.pixels.fit`` with torch on rendered frames and stored as plain
arrays. The layer layout here must match the torch modules there (``conv_layers`` of
3 x 3 convolutions, padding 1, ReLU, 2 x 2 max-pooling, then fully connected layers).

Products go through ``cv2.gemm``, not ``np.matmul``: on a loaded 2-core machine a multi-threaded
OpenBLAS spins on these tiny products and takes 100-400 times longer (16 ms instead of 0.04 ms
for 32 x 144 by 144 x 256, measured here).
"""

from __future__ import annotations

import cv2
import numpy as np

KP_CROP_PX = 32
KP_CHANNELS = 4


def mlp(x: np.ndarray, layers: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Fully connected layers with ReLU between them; weights (out, in) as torch stores them."""
    h = np.ascontiguousarray(x, dtype=np.float32)
    for i, (w, b) in enumerate(layers):
        h = _gemm_t(h, w) + b
        if i < len(layers) - 1:
            np.maximum(h, 0.0, out=h)
    return h


def conv3x3_relu_pool(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, C, H, W) -> (N, O, H/2, W/2): 3x3 convolution (padding 1), ReLU, 2x2 max-pool."""
    n, c, hgt, wid = x.shape
    xp = np.pad(x, ((0, 0), (0, 0), (1, 1), (1, 1)))
    # Columns as nine shifted copies, (N, 9 C, H W); weights reordered to (shift, channel).
    cols = np.concatenate([xp[:, :, dy:dy + hgt, dx:dx + wid] for dy in range(3)
                           for dx in range(3)], axis=1).reshape(n, 9 * c, hgt * wid)
    w2 = np.ascontiguousarray(w.transpose(0, 2, 3, 1).reshape(w.shape[0], 9 * c))
    y = np.stack([cv2.gemm(w2, cols[i], 1.0, None, 0.0) for i in range(n)]) + b[:, None]
    np.maximum(y, 0.0, out=y)
    y = y.reshape(n, -1, hgt, wid)
    # 2x2 max-pool as two strided maxima (a reduction over tiny axes is far slower).
    y = np.maximum(y[:, :, 0::2], y[:, :, 1::2])
    return np.maximum(y[:, :, :, 0::2], y[:, :, :, 1::2])


def keypoint_cnn(x: np.ndarray, convs: list[tuple[np.ndarray, np.ndarray]],
                 head: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """(N, KP_CHANNELS, 32, 32) -> (N, 51): 17 x (x, y) in crop units, then 17 logits."""
    h = np.asarray(x, dtype=np.float32)
    for w, b in convs:
        h = conv3x3_relu_pool(h, w, b)
    return mlp(h.reshape(len(h), -1), head)


def _gemm_t(a: np.ndarray, w: np.ndarray) -> np.ndarray:
    """a (N, in) @ w (out, in).T in float32, single-threaded."""
    if len(a) == 0:
        return np.zeros((0, w.shape[0]), np.float32)
    return cv2.gemm(a, np.ascontiguousarray(w, dtype=np.float32), 1.0, None, 0.0,
                    flags=cv2.GEMM_2_T)
