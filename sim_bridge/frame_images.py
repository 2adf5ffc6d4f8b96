"""Saving what each robot's camera saw, for ``swarm sim --save-images DIR`` and for figures.

``save_frame_images(frame, out_dir)`` writes ``out_dir/<robot>/frame_<n>.png`` for every robot
of a ``WorldFrame`` from a rendering world (``World(..., detector="pixels")`` or with a
``RenderConfig``): the images exactly as the detector received them, after degradation.
``annotate=True`` draws the frame's detections on a copy (people red with their keypoints,
objects cyan), which is what the contact sheet shows.
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np

from sim_bridge.world import WorldFrame
from swarm.classes import ObjectClass
from swarm.observation import FrameObservation

log = logging.getLogger(__name__)

PERSON_BGR = (40, 40, 255)
OBJECT_BGR = (255, 220, 0)
# COCO limbs drawn between keypoints when annotating.
_LIMBS = ((5, 7), (7, 9), (6, 8), (8, 10), (5, 6), (5, 11), (6, 12), (11, 12), (11, 13),
          (13, 15), (12, 14), (14, 16))


def save_frame_images(frame: WorldFrame, out_dir: str | Path, annotate: bool = False
                      ) -> list[Path]:
    """Write every robot's image of ``frame``; returns the paths written."""
    if frame.images is None:
        raise ValueError("this WorldFrame carries no images: build the World with "
                         "detector='pixels' or render=RenderConfig()")
    out = Path(out_dir)
    paths = []
    for obs, img in zip(frame.observations, frame.images, strict=True):
        d = out / obs.robot
        d.mkdir(parents=True, exist_ok=True)
        p = d / f"frame_{frame.frame:06d}.png"
        if not cv2.imwrite(str(p), draw_detections(img, obs) if annotate else img):
            raise OSError(f"could not write {p}")
        paths.append(p)
    return paths


def draw_detections(image: np.ndarray, obs: FrameObservation, scale: int = 1) -> np.ndarray:
    """A copy of ``image`` (optionally enlarged ``scale`` times) with ``obs`` drawn on it."""
    img = image if scale == 1 else cv2.resize(image, None, fx=scale, fy=scale,
                                              interpolation=cv2.INTER_NEAREST)
    img = img.copy()
    for c, box, conf in zip(obs.classes, obs.boxes_px, obs.confs, strict=True):
        p = np.round(np.asarray(box) * scale).astype(int)
        colour = PERSON_BGR if c == ObjectClass.HUMAN else OBJECT_BGR
        cv2.rectangle(img, (p[0], p[1]), (p[2] + scale - 1, p[3] + scale - 1), colour, 1)
        name = ObjectClass(int(c)).name.lower().replace("_machine", "")
        cv2.putText(img, f"{name} {conf:.2f}", (p[0], max(8, p[1] - 2)),
                    cv2.FONT_HERSHEY_PLAIN, 0.7 * max(1, scale) ** 0.5, colour, 1, cv2.LINE_AA)
    for kp in obs.keypoints.values():
        pts = np.round(kp[:, :2] * scale).astype(int)
        for a, b in _LIMBS:
            if kp[a, 2] >= 0.3 and kp[b, 2] >= 0.3:
                cv2.line(img, tuple(pts[a]), tuple(pts[b]), (80, 255, 80), 1, cv2.LINE_AA)
    return img
