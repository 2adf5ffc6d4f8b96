"""Drawing primitives into the image and, when asked, into the label maps.

Three primitives cover the scene: convex polygons (box faces, floor, walls), thick segments
(limbs) and discs (heads, hands). Coordinates reach OpenCV with 4 bits of sub-pixel precision so
that small, far objects keep their shape. The label maps (semantic label, instance index) are
drawn with exactly the same calls, so they are pixel-true ground truth of the image.
"""

from __future__ import annotations

import cv2
import numpy as np

from sim_bridge.render.camera_space import CameraView

SHIFT = 4
_SCALE = float(1 << SHIFT)
# Projected coordinates are clamped here before fixed-point conversion (OpenCV clips the rest).
_LIMIT_PX = 30000.0


class Canvas:
    """An image (H, W, 3) uint8 BGR plus optional semantic and instance label maps."""

    def __init__(self, view: CameraView, background_bgr: tuple[float, float, float],
                 with_labels: bool, antialias: bool, background_label: int = 0) -> None:
        cam = view.cam
        self.view = view
        self.image = np.empty((cam.height_px, cam.width_px, 3), np.uint8)
        self.image.reshape(-1, 3)[:] = np.round(background_bgr).astype(np.uint8)
        self.labels = (np.full((cam.height_px, cam.width_px), background_label, np.uint8)
                       if with_labels else None)
        self.instances = np.zeros((cam.height_px, cam.width_px), np.uint8) if with_labels \
            else None
        self.line_type = cv2.LINE_AA if antialias else cv2.LINE_8
        self.instance = 0

    def _fixed(self, uv: np.ndarray) -> np.ndarray:
        return np.round(np.clip(uv, -_LIMIT_PX, _LIMIT_PX) * _SCALE).astype(np.int32)

    def polygon(self, pc: np.ndarray, bgr: tuple[float, float, float], label: int) -> None:
        """Fill a convex polygon given in camera coordinates (clipped at the near plane)."""
        pc = self.view.clip_polygon(pc)
        if len(pc) < 3:
            return
        pts = self._fixed(self.view.project(pc))
        cv2.fillConvexPoly(self.image, pts, bgr, self.line_type, SHIFT)
        if self.labels is not None:
            cv2.fillConvexPoly(self.labels, pts, label, cv2.LINE_8, SHIFT)
            cv2.fillConvexPoly(self.instances, pts, self.instance, cv2.LINE_8, SHIFT)

    def segment(self, a: np.ndarray, b: np.ndarray, width_m: float,
                bgr: tuple[float, float, float], label: int) -> None:
        """A thick line of real width ``width_m`` between camera points (a limb, a tile joint)."""
        seg = self.view.clip_segment(a, b)
        if seg is None:
            return
        a, b = seg
        z = 0.5 * (a[2] + b[2])
        thick = max(1, round(width_m * self.view.cam.fx_px / z))
        uv = self._fixed(self.view.project(np.stack([a, b])))
        p0, p1 = (int(uv[0, 0]), int(uv[0, 1])), (int(uv[1, 0]), int(uv[1, 1]))
        cv2.line(self.image, p0, p1, bgr, thick, self.line_type, SHIFT)
        if self.labels is not None:
            cv2.line(self.labels, p0, p1, label, thick, cv2.LINE_8, SHIFT)
            cv2.line(self.instances, p0, p1, self.instance, thick, cv2.LINE_8, SHIFT)

    def segments(self, ab: np.ndarray, bgr: tuple[float, float, float], label: int) -> None:
        """Many 1-pixel lines (S, 2, 3) in camera coordinates in one call (the tile joints)."""
        a, b = ab[:, 0], ab[:, 1]
        near = self.view.near_m
        keep = (a[:, 2] >= near) | (b[:, 2] >= near)
        a, b = a[keep].copy(), b[keep].copy()
        for p, q in ((a, b), (b, a)):
            behind = p[:, 2] < near
            t = (near - p[behind, 2]) / (q[behind, 2] - p[behind, 2])
            p[behind] = p[behind] + t[:, None] * (q[behind] - p[behind])
        if len(a) == 0:
            return
        uv = self._fixed(self.view.project(np.concatenate([a, b]))).reshape(2, -1, 2)
        lines = list(np.ascontiguousarray(uv.transpose(1, 0, 2)))
        cv2.polylines(self.image, lines, False, bgr, 1, self.line_type, SHIFT)
        if self.labels is not None:
            cv2.polylines(self.labels, lines, False, label, 1, cv2.LINE_8, SHIFT)

    def disc(self, c: np.ndarray, radius_m: float, bgr: tuple[float, float, float],
             label: int) -> None:
        """A filled disc of real radius ``radius_m`` at camera point ``c`` (a head, a hand)."""
        if c[2] < self.view.near_m:
            return
        uv = self._fixed(self.view.project(c[None]))[0]
        r = max(8, round(radius_m * self.view.cam.fx_px / c[2] * _SCALE))
        centre = (int(uv[0]), int(uv[1]))
        cv2.circle(self.image, centre, r, bgr, -1, self.line_type, SHIFT)
        if self.labels is not None:
            cv2.circle(self.labels, centre, r, label, -1, cv2.LINE_8, SHIFT)
            cv2.circle(self.instances, centre, r, self.instance, -1, cv2.LINE_8, SHIFT)
