r"""Pose keypoints of a human, normalised to its box: the 34 numbers beside the embedding.

For COCO-17 keypoints :math:`(x_k, y_k, s_k)` and the human's box with centre
:math:`(b_x, b_y)` and height :math:`b_h` (pixels):

.. math::
    f_{2k} = (x_k - b_x) / b_h, \qquad f_{2k+1} = (y_k - b_y) / b_h,

and :math:`f_{2k} = f_{2k+1} = 0` where :math:`s_k < 0.3` or the human is not seen. Dividing by
the box height removes the distance to the camera; what is left is posture (stride, arm swing,
the side the body faces), which hints at where the worker is going.
"""

from __future__ import annotations

import numpy as np

from swarm.classes import NUM_KEYPOINTS, ObjectClass
from swarm.observation import FrameObservation

KEYPOINT_DIM = 2 * NUM_KEYPOINTS
# Keypoints the pose model is less sure of than this are treated as missing.
KEYPOINT_MIN_CONF = 0.3


def human_box_index(obs: FrameObservation, human: int) -> int | None:
    """Detection index of ``human``'s box (the most confident one), None if not detected."""
    idx = np.flatnonzero((obs.classes == ObjectClass.HUMAN) & (obs.tracks == human))
    if len(idx) == 0:
        return None
    return int(idx[np.argmax(obs.confs[idx])])


def keypoint_features(kp: np.ndarray | None, box_px: np.ndarray | None,
                      min_conf: float = KEYPOINT_MIN_CONF) -> np.ndarray:
    """kp (17, 3) x_px, y_px, conf and box (4,) x1, y1, x2, y2 -> (34,) float32."""
    out = np.zeros((NUM_KEYPOINTS, 2), dtype=np.float32)
    if kp is None or box_px is None:
        return out.reshape(-1)
    b = np.asarray(box_px, dtype=np.float64)
    bh = max(float(b[3] - b[1]), 1.0)
    bx, by = 0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])
    ok = np.asarray(kp[:, 2]) >= min_conf
    out[ok, 0] = (kp[ok, 0] - bx) / bh
    out[ok, 1] = (kp[ok, 1] - by) / bh
    return out.reshape(-1)


def observation_keypoints(obs: FrameObservation, human: int) -> np.ndarray:
    """(34,) keypoint feature of ``human`` in ``obs`` (zeros if the human is not seen)."""
    i = human_box_index(obs, human)
    if i is None:
        return np.zeros(KEYPOINT_DIM, dtype=np.float32)
    return keypoint_features(obs.keypoints.get(human), obs.boxes_px[i])
