r"""Flat-floor monocular geometry: from a detection box to a point on the floor plane.

A robot's camera is a pinhole with its optical axis horizontal at height :math:`h`
(``CameraModel.mount_height_m``), no roll. A floor point at forward distance :math:`z` and
lateral offset :math:`x` (camera right) images at

.. math::
    u = c_x + f_x \frac{x}{z}, \qquad v = c_y + f_y \frac{h}{z},

so the bottom-centre pixel :math:`(u, v)` of a box standing on the floor gives back

.. math::
    z = \frac{f_y h}{v - c_y} \quad (v > c_y), \qquad x = \frac{(u - c_x) z}{f_x}.

When :math:`v \le c_y` (the box bottom is at or above the horizon: a clipped box, a noisy
detection) the range comes from the box height instead, :math:`z = f_y H_c / h_{px}` with a
nominal height :math:`H_c` for the class. The Euclidean range :math:`\sqrt{x^2 + z^2}` is clamped
to the camera's ``range_m``. Robot frame is x forward, y left (REP 103); the world frame follows
from the robot pose :math:`(p_x, p_y, \psi)`:

.. math::
    \begin{bmatrix} X \\ Y \end{bmatrix} =
    \begin{bmatrix} p_x \\ p_y \end{bmatrix} +
    \begin{bmatrix} \cos\psi & -\sin\psi \\ \sin\psi & \cos\psi \end{bmatrix}
    \begin{bmatrix} z \\ -x \end{bmatrix}.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.classes import ObjectClass
from swarm.observation import CameraModel

# Nominal heights (metres) of each detector class, used only for the box-height fallback.
NOMINAL_HEIGHT_M: dict[int, float] = {
    ObjectClass.HUMAN: 1.75,
    ObjectClass.CRATE: 0.6,
    ObjectClass.BOX: 0.4,
    ObjectClass.PALLET: 0.15,
    ObjectClass.DESK: 0.75,
    ObjectClass.CHAIR: 0.9,
    ObjectClass.DRAWER: 0.7,
    ObjectClass.COMPUTER: 0.45,
    ObjectClass.WORKBENCH: 0.9,
    ObjectClass.CNC_MACHINE: 1.8,
    ObjectClass.TABLE: 0.75,
}
DEFAULT_HEIGHT_M = 1.0
# Nearest forward distance a detection can be placed at: keeps 1/z finite for boxes that touch
# the bottom image row.
MIN_FORWARD_M = 0.1

_HEIGHT_LUT = np.array(
    [NOMINAL_HEIGHT_M.get(c, DEFAULT_HEIGHT_M) for c in range(max(NOMINAL_HEIGHT_M) + 1)],
    dtype=np.float64,
)


@dataclass(frozen=True)
class FloorPoints:
    """Detections placed on the floor. All arrays have shape (M,), float64.

    ``forward_m``/``left_m`` are in the robot frame, ``range_m`` their norm, ``bearing_rad``
    ``atan2(left, forward)`` (positive to the left), ``world_x_m``/``world_y_m`` in the world.
    """

    forward_m: np.ndarray
    left_m: np.ndarray
    range_m: np.ndarray
    bearing_rad: np.ndarray
    world_x_m: np.ndarray
    world_y_m: np.ndarray

    @property
    def world_xy(self) -> np.ndarray:
        """(M, 2) world positions in metres."""
        return np.stack([self.world_x_m, self.world_y_m], axis=-1)


def nominal_heights(classes: np.ndarray) -> np.ndarray:
    """(M,) nominal heights in metres for class ids (unknown ids get ``DEFAULT_HEIGHT_M``)."""
    c = np.asarray(classes, dtype=np.int64)
    out = np.full(c.shape, DEFAULT_HEIGHT_M, dtype=np.float64)
    ok = (c >= 0) & (c < len(_HEIGHT_LUT))
    out[ok] = _HEIGHT_LUT[c[ok]]
    return out


def robot_to_world(forward_m: np.ndarray, left_m: np.ndarray,
                   pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotate and translate robot-frame points (M,) into the world frame with pose (3,)."""
    px, py, yaw = (float(p) for p in pose[:3])
    c, s = np.cos(yaw), np.sin(yaw)
    return px + c * forward_m - s * left_m, py + s * forward_m + c * left_m


def floor_from_pixels(u_px: np.ndarray, v_px: np.ndarray, box_h_px: np.ndarray,
                      classes: np.ndarray, camera: CameraModel, pose: np.ndarray) -> FloorPoints:
    """Back-project floor-contact pixels (u, v), each (M,), to robot and world frames.

    ``box_h_px`` (M,) and ``classes`` (M,) feed the fallback for pixels at or above the horizon.
    """
    u = np.asarray(u_px, dtype=np.float64)
    v = np.asarray(v_px, dtype=np.float64)
    h_px = np.maximum(np.asarray(box_h_px, dtype=np.float64), 1.0)
    dv = v - camera.cy_px
    below = dv > 0.0
    z_floor = camera.fy_px * camera.mount_height_m / np.where(below, dv, 1.0)
    z_height = camera.fy_px * nominal_heights(classes) / h_px
    z = np.where(below, z_floor, z_height)
    z = np.maximum(z, MIN_FORWARD_M)
    x_right = (u - camera.cx_px) * z / camera.fx_px
    rng = np.hypot(z, x_right)
    scale = np.where(rng > camera.range_m, camera.range_m / np.maximum(rng, 1e-9), 1.0)
    fwd, left = z * scale, -x_right * scale
    rng = rng * scale
    wx, wy = robot_to_world(fwd, left, pose)
    return FloorPoints(fwd, left, rng, np.arctan2(left, fwd), wx, wy)


def floor_from_boxes(boxes_px: np.ndarray, classes: np.ndarray, camera: CameraModel,
                     pose: np.ndarray) -> FloorPoints:
    """Place each box (M, 4) as x1, y1, x2, y2 on the floor by its bottom-centre pixel."""
    b = np.asarray(boxes_px, dtype=np.float64).reshape(-1, 4)
    u = 0.5 * (b[:, 0] + b[:, 2])
    return floor_from_pixels(u, b[:, 3], b[:, 3] - b[:, 1], classes, camera, pose)
