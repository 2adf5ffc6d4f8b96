"""Shaded boxes: station objects, racks, robots and the workers' torsos.

A box is any hexahedron given by 8 corners, the bottom four then the top four, both in the
same rotational order. Only the faces turned towards the camera are drawn (back-face culling):
the visible faces of a convex solid never overlap, so a box needs no sorting of its own, and
each face gets its own Lambert shade from the episode's light. ``BoxSet`` does the geometry of
many boxes at once (the static furniture of a layout), which is what keeps a frame cheap.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from sim_bridge.render.canvas import Canvas
from sim_bridge.render.lighting import Lighting

# Face index lists over the 8 corners: bottom, top, then the four sides.
_FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6],
                   [3, 0, 4, 7]])


def _face_normals(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals and centres of the faces of boxes (N, 8, 3) -> (N, 6, 3) each."""
    faces = corners[:, _FACES]                                     # (N, 6, 4, 3)
    centres = faces.mean(axis=2)
    normals = np.cross(faces[:, :, 1] - faces[:, :, 0], faces[:, :, 2] - faces[:, :, 0])
    out = centres - corners.mean(axis=1, keepdims=True)
    normals *= np.where(np.sum(normals * out, axis=-1) < 0, -1.0, 1.0)[..., None]
    normals /= np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-12)
    return normals, centres


class BoxSet:
    """Fixed boxes (N, 8, 3) with albedos and labels; draws box i of the current view."""

    def __init__(self, corners: np.ndarray, albedos_rgb: np.ndarray, labels: list[int]) -> None:
        self.corners = np.asarray(corners, dtype=np.float64).reshape(-1, 8, 3)
        self.albedos = np.asarray(albedos_rgb, dtype=np.float64).reshape(-1, 3)
        self.labels = list(labels)
        self.normals, self.centres = _face_normals(self.corners)
        self._pc: np.ndarray | None = None
        self._facing: np.ndarray | None = None
        self._bgr: list[list[tuple[float, float, float]]] = []

    def prepare(self, canvas: Canvas, light: Lighting) -> None:
        """Transform every box into the view of ``canvas`` (call once per view)."""
        view = canvas.view
        self._pc = view.to_cam(self.corners.reshape(-1, 3)).reshape(-1, 8, 3)
        self._facing = np.sum(self.normals * (self.centres - view.eye), axis=-1) < 0
        self._bgr = _colours(self, light)

    def draw(self, canvas: Canvas, i: int) -> None:
        assert self._pc is not None and self._facing is not None
        pc = self._pc[i]
        for f in np.flatnonzero(self._facing[i]):
            canvas.polygon(pc[_FACES[f]], self._bgr[i][f], self.labels[i])


@lru_cache(maxsize=16)
def _colours(boxes: BoxSet, light: Lighting) -> list[list[tuple[float, float, float]]]:
    """Face colours of every box under one light (a light lasts a whole episode)."""
    shades = light.shade(boxes.normals.reshape(-1, 3)).reshape(-1, 6)
    return [[light.bgr(boxes.albedos[i], float(shades[i, f])) for f in range(6)]
            for i in range(len(boxes.corners))]


def draw_box(canvas: Canvas, corners: np.ndarray, albedo_rgb: tuple[float, float, float],
             light: Lighting, label: int) -> None:
    """Draw the camera-facing faces of one box with world corners (8, 3)."""
    corners = np.asarray(corners, dtype=np.float64)[None]
    normals, centres = _face_normals(corners)
    normals, centres = normals[0], centres[0]
    facing = np.sum(normals * (centres - canvas.view.eye), axis=1) < 0
    if not facing.any():
        return
    shades = light.shade(normals)
    pc_all = canvas.view.to_cam(corners[0])
    for f in np.flatnonzero(facing):
        canvas.polygon(pc_all[_FACES[f]], light.bgr(albedo_rgb, float(shades[f])), label)


def box_corners(footprint: np.ndarray, z0_m: float, z1_m: float) -> np.ndarray:
    """(8, 3) corners of the prism of a footprint (4, 2) between two heights."""
    fp = np.asarray(footprint, dtype=np.float64)
    return np.vstack([np.c_[fp, np.full(4, z0_m)], np.c_[fp, np.full(4, z1_m)]])
