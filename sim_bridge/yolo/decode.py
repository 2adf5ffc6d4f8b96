"""Letterboxing in, YOLO's raw output to boxes out: threshold, per-class NMS, back to the image.

Letterboxing is Ultralytics' own (``LetterBox(auto=False)``): scale to fit the model input
keeping the aspect ratio, centre, pad with grey 114; ``undo`` maps input pixels back to the
camera image, so that boxes and keypoints come out in the image the robot took.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sim_bridge.yolo.model import BOX_CHANNELS, NUM_KEYPOINTS

PAD_VALUE = 114


@dataclass(frozen=True)
class Letterbox:
    scale: float
    pad_x_px: int
    pad_y_px: int

    def undo_xy(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) input pixels -> image pixels."""
        return (xy - np.array([self.pad_x_px, self.pad_y_px], np.float32)) / self.scale


def letterbox(image_bgr: np.ndarray, input_hw: tuple[int, int]) -> tuple[np.ndarray, Letterbox]:
    """(1, 3, H, W) float32 RGB in [0, 1] of the image, and how to undo it."""
    h, w = image_bgr.shape[:2]
    H, W = input_hw
    r = min(H / h, W / w)
    nw, nh = round(w * r), round(h * r)
    dw, dh = (W - nw) / 2, (H - nh) / 2
    img = image_bgr if (nw, nh) == (w, h) else \
        cv2.resize(image_bgr, (nw, nh), interpolation=cv2.INTER_LINEAR)
    top, left = round(dh - 0.1), round(dw - 0.1)
    img = cv2.copyMakeBorder(img, top, H - nh - top, left, W - nw - left, cv2.BORDER_CONSTANT,
                             value=(PAD_VALUE, PAD_VALUE, PAD_VALUE))
    x = np.ascontiguousarray(img[:, :, ::-1].transpose(2, 0, 1)[None], dtype=np.float32)
    x *= 1.0 / 255.0
    return x, Letterbox(r, left, top)


@dataclass
class Detections:
    """K detections in image pixels, best first."""

    boxes_px: np.ndarray      # (K, 4) x1, y1, x2, y2
    scores: np.ndarray        # (K,)
    model_classes: np.ndarray  # (K,) the model's class index
    keypoints: np.ndarray     # (K, 17, 3) x_px, y_px, conf; zeros for a detection model
    # Anchors above the threshold with a NaN or infinite value, dropped (a broken model).
    nonfinite: int = 0


def decode(raw: np.ndarray, num_classes: int, pose: bool, lb: Letterbox,
           image_wh: tuple[int, int], conf_threshold: float, iou_threshold: float,
           max_detections: int) -> Detections:
    """Detections of one (4 + C [+ 51], N) output: each anchor's best class above the threshold,
    NMS within each class, then boxes and keypoints un-letterboxed and clipped to the image."""
    scores_all = raw[BOX_CHANNELS:BOX_CHANNELS + num_classes]
    cls = np.argmax(scores_all, axis=0)
    score = scores_all[cls, np.arange(raw.shape[1])]
    above = score >= conf_threshold
    finite = np.isfinite(raw).all(axis=0)
    keep = np.flatnonzero(above & finite)
    cx, cy, bw, bh = raw[:4, keep]
    xywh = np.stack([cx - bw / 2, cy - bh / 2, bw, bh], axis=1).astype(np.float32)
    if len(keep):
        picked = cv2.dnn.NMSBoxesBatched(xywh.tolist(), score[keep].tolist(), cls[keep].tolist(),
                                         conf_threshold, iou_threshold)
        picked = np.asarray(picked, dtype=np.int64).reshape(-1)
        picked = picked[np.argsort(-score[keep][picked], kind="stable")][:max_detections]
    else:
        picked = np.zeros(0, np.int64)
    idx = keep[picked]
    w, h = image_wh
    xy1 = lb.undo_xy(xywh[picked, :2])
    xy2 = lb.undo_xy(xywh[picked, :2] + xywh[picked, 2:])
    boxes = np.concatenate([xy1, xy2], axis=1)
    boxes[:, [0, 2]] = np.clip(boxes[:, [0, 2]], 0, w - 1)
    boxes[:, [1, 3]] = np.clip(boxes[:, [1, 3]], 0, h - 1)
    kps = np.zeros((len(idx), NUM_KEYPOINTS, 3), np.float32)
    if pose and len(idx):
        k = raw[BOX_CHANNELS + num_classes:, idx].T.reshape(len(idx), NUM_KEYPOINTS, 3)
        kps[:, :, :2] = lb.undo_xy(k[:, :, :2])
        kps[:, :, 0] = np.clip(kps[:, :, 0], 0, w - 1)
        kps[:, :, 1] = np.clip(kps[:, :, 1], 0, h - 1)
        kps[:, :, 2] = np.clip(k[:, :, 2], 0.0, 1.0)
    return Detections(boxes.astype(np.float32), score[idx].astype(np.float32),
                      cls[idx].astype(np.int64), kps, int((above & ~finite).sum()))
