"""World to camera coordinates, near-plane clipping and projection for one robot's view.

The model is exactly that of ``sim_bridge.detector.project``: the optical centre at the robot's
(x, y) and ``mount_height_m``, the axis horizontal along the robot's yaw, no roll. Camera
coordinates are x right, y down, z forward (depth), so that u = cx + fx x / z and
v = cy + fy y / z. Anything drawn is first clipped at z = near: a polygon that reaches behind
the camera would otherwise project to nonsense.
"""

from __future__ import annotations

import numpy as np

from swarm.observation import CameraModel


class CameraView:
    """One camera pose: transforms, clipping and projection into the rendered image."""

    def __init__(self, pose: np.ndarray, cam: CameraModel, near_m: float) -> None:
        self.cam = cam
        self.near_m = near_m
        self._f = np.array([cam.fx_px, cam.fy_px])
        self._c = np.array([cam.cx_px, cam.cy_px])
        self.eye = np.array([pose[0], pose[1], cam.mount_height_m], dtype=np.float64)
        c, s = float(np.cos(pose[2])), float(np.sin(pose[2]))
        self.forward_xy = np.array([c, s])
        # Rows map a world offset to (right, down, forward).
        self.rot = np.array([[s, -c, 0.0], [0.0, 0.0, -1.0], [c, s, 0.0]])

    def to_cam(self, points: np.ndarray) -> np.ndarray:
        """(P, 3) world points -> (P, 3) camera coordinates."""
        return (np.asarray(points, dtype=np.float64) - self.eye) @ self.rot.T

    def project(self, pc: np.ndarray) -> np.ndarray:
        """(P, 3) camera points with z > 0 -> (P, 2) pixels."""
        uv = pc[:, :2] / pc[:, 2:3]
        uv *= self._f
        uv += self._c
        return uv

    def clip_polygon(self, pc: np.ndarray) -> np.ndarray:
        """Sutherland-Hodgman clip of a convex polygon (N, 3) to z >= near; may be empty."""
        z = pc[:, 2]
        near = self.near_m
        if np.all(z >= near):
            return pc
        if np.all(z < near):
            return pc[:0]
        out = []
        n = len(pc)
        for i in range(n):
            a, b = pc[i], pc[(i + 1) % n]
            a_in, b_in = a[2] >= near, b[2] >= near
            if a_in:
                out.append(a)
            if a_in != b_in:
                t = (near - a[2]) / (b[2] - a[2])
                out.append(a + t * (b - a))
        return np.asarray(out)

    def clip_segment(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Segment (camera coordinates) clipped to z >= near, None when wholly behind."""
        near = self.near_m
        if a[2] < near and b[2] < near:
            return None
        if a[2] < near:
            a = a + (near - a[2]) / (b[2] - a[2]) * (b - a)
        elif b[2] < near:
            b = b + (near - b[2]) / (a[2] - b[2]) * (a - b)
        return a, b

    def depth_xy(self, xy: np.ndarray) -> np.ndarray:
        """Forward distance of floor points (P, 2)."""
        return (np.asarray(xy, dtype=np.float64) - self.eye[:2]) @ self.forward_xy
