"""A worker's crop for the keypoint network, and its output back in image pixels.

The crop is a square window around the figure's box (20% margin) resampled to 32 x 32, with
four channels: this worker's clothing mask, skin, hair and the image's luminance (limbs in
front of the torso, and the darker boots, show only as a change of shade). Keypoints are
regressed in window units, so a figure cut by an occluder can still get its hidden ankles below
the window's visible part.
"""

from __future__ import annotations

import cv2
import numpy as np

from sim_bridge.pixels.nets import KP_CHANNELS, KP_CROP_PX
from sim_bridge.render import palette

MARGIN = 1.2


def person_window(box: np.ndarray) -> tuple[int, int, int]:
    """(x0, y0, side) of the square crop window around a box (x1, y1, x2, y2)."""
    x1, y1, x2, y2 = (float(v) for v in box)
    side = int(np.ceil(max(x2 - x1 + 1, y2 - y1 + 1) * MARGIN)) + 2
    cx, cy = 0.5 * (x1 + x2 + 1), 0.5 * (y1 + y2 + 1)
    return round(cx - side / 2), round(cy - side / 2), side


def person_crop(labels: np.ndarray, gray: np.ndarray, human_id: int,
                window: tuple[int, int, int]) -> np.ndarray:
    """(KP_CHANNELS, 32, 32) float32 network input for one worker."""
    x0, y0, side = window
    H, W = labels.shape
    buf = np.zeros((side, side, KP_CHANNELS), np.float32)
    sx0, sy0 = max(0, x0), max(0, y0)
    sx1, sy1 = min(W, x0 + side), min(H, y0 + side)
    if sx1 > sx0 and sy1 > sy0:
        lab = labels[sy0:sy1, sx0:sx1]
        dst = buf[sy0 - y0:sy1 - y0, sx0 - x0:sx1 - x0]
        dst[..., 0] = lab == palette.clothing_label(human_id)
        dst[..., 1] = lab == palette.SKIN
        dst[..., 2] = lab == palette.HAIR
        dst[..., 3] = gray[sy0:sy1, sx0:sx1] * (1.0 / 255.0)
    interp = cv2.INTER_AREA if side >= KP_CROP_PX else cv2.INTER_LINEAR
    small = cv2.resize(buf, (KP_CROP_PX, KP_CROP_PX), interpolation=interp)
    return np.ascontiguousarray(small.transpose(2, 0, 1))


def keypoints_to_pixels(out: np.ndarray, window: tuple[int, int, int]) -> np.ndarray:
    """Network output (51,) -> (17, 3) x_px, y_px, visibility probability."""
    x0, y0, side = window
    xy = out[:34].reshape(17, 2) * side + np.array([x0, y0])
    p = 1.0 / (1.0 + np.exp(-np.clip(out[34:51], -30, 30)))
    return np.c_[xy, p].astype(np.float32)


def pixels_to_targets(kp_px: np.ndarray, window: tuple[int, int, int]) -> np.ndarray:
    """(17, 2) pixel keypoints -> (34,) regression targets in window units."""
    x0, y0, side = window
    return ((np.asarray(kp_px, dtype=np.float64) - np.array([x0, y0])) / side).reshape(-1)
