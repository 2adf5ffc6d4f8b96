"""Outputs in YOLO's layouts for the ONNX detector tests: anchors written one by one."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim_bridge.yolo.class_map import COCO80
from sim_bridge.yolo.graphs import constant_model, save

PERSON, BICYCLE, CHAIR, TABLE = 0, 1, COCO80.index("chair"), COCO80.index("dining table")


def detect_output(anchors: list[tuple[tuple[float, float, float, float], int, float]],
                  num_classes: int = 80, extra: int = 0) -> np.ndarray:
    """[1, 4 + C, N]: each anchor (cx, cy, w, h in input pixels, class, score); the other
    classes of an anchor score 0.01."""
    out = np.full((1, 4 + num_classes + extra, len(anchors)), 0.01, np.float32)
    for n, (box, cls, score) in enumerate(anchors):
        out[0, :4, n] = box
        out[0, 4 + cls, n] = score
    return out


def pose_output(people: list[tuple[tuple[float, float, float, float], float, np.ndarray]]
                ) -> np.ndarray:
    """[1, 56, N]: each person (box, score, (17, 3) keypoints in input pixels)."""
    out = np.zeros((1, 56, len(people)), np.float32)
    for n, (box, score, kp) in enumerate(people):
        out[0, :4, n] = box
        out[0, 4, n] = score
        out[0, 5:, n] = np.asarray(kp, np.float32).reshape(-1)
    return out


def write(tmp: Path, name: str, output: np.ndarray, **kw) -> Path:
    return save(constant_model(output, **kw), tmp / name)
