r"""A frame's person detections as floor points in the world frame, with an uncertainty.

Each person box is placed on the floor by its bottom-centre pixel (:mod:`swarm.geometry`)
through the robot's *reported* pose, which carries localisation error. Where the detection's
ankle keypoints are visible, their row is a second, sharper measurement of the range: an
ankle at height :math:`h_a` above the floor images at :math:`v_a = c_y + f_y (h - h_a) / z`, so
both rows measure the inverse range linearly,

.. math::
    \frac{1}{z} = \frac{v_b - c_y}{f_y h} = \frac{\bar v_a - c_y}{f_y (h - h_a)},

and the two are combined by their inverse variances: the box's bottom edge jitters by
:attr:`Placement.box_row_std` of the box height, each ankle by
:attr:`Placement.ankle_row_std` (the mean of two ankles by that over :math:`\sqrt 2`).
Both ankles swing about the body's centre when walking, so their mean is where the worker
stands; the box bottom is the lower foot's. With the geometric detector this halves the range
error from 4 to 12 m (docs/association.md, "Placement"); each detector kind has its
:data:`PLACEMENTS` entry.

The placement error is elongated along the viewing ray: the range comes from the rows, the
bearing from the box's column, and a pixel of the first moves a far worker much more than a
pixel of the second. Both standard deviations grow linearly with range :math:`r`,

.. math::
    \sigma_\parallel(r) = a_\parallel + b_\parallel r, \qquad
    \sigma_\perp(r) = a_\perp + b_\perp r .

The robot's own localisation error shifts every detection of a frame alike (a bias, slowly
varying): it does not enter here, where one robot compares its own detections, and is added
where robots compare each other's (:mod:`swarm.tracking.fleet`).

The appearance descriptor is the box's mean colour (RGB in [0, 1], the frame's ``colors``):
what a detector node measures of the crop, and what tells workers in different clothes apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm.classes import KEYPOINTS, ObjectClass
from swarm.geometry import MIN_FORWARD_M, NOMINAL_HEIGHT_M
from swarm.observation import CameraModel, FrameObservation

# Floor-placement error of a person box, along the viewing ray and across it. Along it the
# range comes from the box's bottom row, a few pixels of which move a far worker by tens of
# centimetres (and a box cut by the image's bottom edge falls back to its height); across it
# only the column counts. Measured on the simulator's geometric detector without pose noise
# (docs/association.md): range error std 0.21-0.47 m, cross-range 0.06-0.10 m from 0 to 16 m,
# with the box alone; kept where the ankles sharpen the range (tighter, it lowered IDF1).
RANGE_SIGMA0_M = 0.22
RANGE_SIGMA_PER_M = 0.025
CROSS_SIGMA0_M = 0.06
CROSS_SIGMA_PER_M = 0.005
PERSON_HEIGHT_M = NOMINAL_HEIGHT_M[ObjectClass.HUMAN]


@dataclass(frozen=True)
class Placement:
    """How a detector's rows place a person (module docstring): the noise of the box's bottom
    edge and of one ankle keypoint's row, as shares of the box height."""

    # The simulator's geometric detector jitters each box edge by 3 % of the box height and
    # each keypoint by 2 % (sim_bridge/detector.py): the ankles halve the range error there.
    box_row_std: float = 0.03
    # None: the box alone, for a detector without keypoints or whose ankles are no sharper
    # than its boxes (the pixel detector's small pose CNN beyond 4 m, docs/association.md).
    ankle_row_std: float | None = 0.02
    # An ankle counts where its confidence says it is seen: the simulator's visible points
    # score about 0.88, hidden ones about 0.18.
    ankle_min_conf: float = 0.5

    def __post_init__(self) -> None:
        if not self.box_row_std > 0:
            raise ValueError(f"box_row_std must be positive, got {self.box_row_std}")
        if self.ankle_row_std is not None and not self.ankle_row_std > 0:
            raise ValueError(f"ankle_row_std must be positive or None, got {self.ankle_row_std}")
        if not 0 <= self.ankle_min_conf <= 1:
            raise ValueError(f"ankle_min_conf must be within 0..1, got {self.ankle_min_conf}")


# Each detector kind's placement (swarm.detector_spec.DETECTOR_KINDS). A user's ONNX export
# is placed by its boxes until its keypoints are measured.
PLACEMENTS: dict[str, Placement] = {
    "geometric": Placement(),
    "pixels": Placement(ankle_row_std=None),
    "onnx": Placement(ankle_row_std=None),
}
# An ankle's nominal height above the floor: 4 % of a person's height.
ANKLE_HEIGHT_M = 0.04 * PERSON_HEIGHT_M
_ANKLES = slice(KEYPOINTS.index("left_ankle"), KEYPOINTS.index("right_ankle") + 1)


# A position measurement in plain floats: x, y (m), its covariance's xx, xy, yy (m^2) and the
# appearance (mean RGB). The trackers' assignment and correction read this form.
Point = tuple[float, float, float, float, float, list[float]]


@dataclass(frozen=True)
class PersonMeasurement:
    """One person detection of one frame.

    row: index of the detection in the frame's arrays; local: the frame's own id of it (the
    ``tracks`` value, keys the keypoints); xy (2,) world floor position (m); cov (2, 2) its
    covariance in the world frame (m^2, elongated along the viewing ray); app (3,) mean RGB;
    range_m: distance from the robot.
    """

    row: int
    local: int
    xy: np.ndarray
    cov: np.ndarray
    app: np.ndarray
    range_m: float
    conf: float

    def point(self) -> Point:
        """This measurement as a :data:`Point`."""
        (rxx, rxy), (_, ryy) = self.cov.tolist()
        x, y = self.xy.tolist()
        return x, y, rxx, rxy, ryy, self.app.tolist()


def ray_covariance(range_m: float, ray_rad: float) -> np.ndarray:
    """World-frame covariance (2, 2) of a floor point at ``range_m`` seen along ``ray_rad``."""
    sr = RANGE_SIGMA0_M + RANGE_SIGMA_PER_M * range_m
    sc = CROSS_SIGMA0_M + CROSS_SIGMA_PER_M * range_m
    c, s = math.cos(ray_rad), math.sin(ray_rad)
    return np.array([[sr * sr * c * c + sc * sc * s * s, (sr * sr - sc * sc) * c * s],
                     [(sr * sr - sc * sc) * c * s, sr * sr * s * s + sc * sc * c * c]])


def _ankle_row(kp: np.ndarray | None, min_conf: float) -> tuple[float, int] | None:
    """The mean image row of a detection's seen ankles and how many there are, if any."""
    if kp is None:
        return None
    # Finite rows only: the wire's checks reject NaN, an in-process detector might not.
    rows = [v for _, v, conf in kp[_ANKLES].tolist() if conf >= min_conf and math.isfinite(v)]
    return (sum(rows) / len(rows), len(rows)) if rows else None


def inverse_range(cam: CameraModel, box_dv_px: float, box_h_px: float,
                  ankles: tuple[float, int] | None, placement: Placement = PLACEMENTS["geometric"]
                  ) -> float:
    """1 / forward distance (1/m) of a person whose box bottom is ``box_dv_px`` below the
    horizon, combined with its seen ankles' mean row (module docstring)."""
    inv_box = box_dv_px / (cam.fy_px * cam.mount_height_m)
    if ankles is None or placement.ankle_row_std is None:
        return inv_box
    above = cam.mount_height_m - ANKLE_HEIGHT_M
    dv = ankles[0] - cam.cy_px
    if dv <= 0.0 or above <= 0.0:  # the ankles at or above the horizon: the box alone
        return inv_box
    inv_ankle = dv / (cam.fy_px * above)
    # Inverse variances of the two: row noise over the slope of 1/z in the row.
    w_box = (cam.fy_px * cam.mount_height_m / (placement.box_row_std * box_h_px)) ** 2
    w_ankle = ankles[1] * (cam.fy_px * above / (placement.ankle_row_std * box_h_px)) ** 2
    return (w_box * inv_box + w_ankle * inv_ankle) / (w_box + w_ankle)


def measure_persons(obs: FrameObservation, placement: Placement = PLACEMENTS["geometric"]
                    ) -> list[PersonMeasurement]:
    """Every person detection of ``obs`` placed on the floor (row order).

    The same flat-floor placement as :func:`swarm.geometry.floor_from_boxes`, in plain floats
    (a frame has a handful of persons, and NumPy's per-call overhead would dominate), with the
    ankles' row where they are seen and ``placement`` trusts them.
    """
    rows = np.flatnonzero(obs.classes == ObjectClass.HUMAN).tolist()
    if not rows:
        return []
    cam = obs.camera
    px, py, yaw = (float(v) for v in obs.pose[:3])
    c, s = math.cos(yaw), math.sin(yaw)
    boxes = obs.boxes_px[rows].tolist()
    colors = obs.colors[rows].astype(np.float64)
    out = []
    for i, r in enumerate(rows):
        x1, y1, x2, y2 = boxes[i]
        u, dv = 0.5 * (x1 + x2), y2 - cam.cy_px
        if dv > 0.0:  # the box bottom below the horizon: range from the floor contact
            ankles = None if placement.ankle_row_std is None else \
                _ankle_row(obs.keypoints.get(int(obs.tracks[r])), placement.ankle_min_conf)
            z = 1.0 / inverse_range(cam, dv, max(y2 - y1, 1.0), ankles, placement)
        else:  # at or above it: from the box height and a person's nominal height
            z = cam.fy_px * PERSON_HEIGHT_M / max(y2 - y1, 1.0)
        z = max(z, MIN_FORWARD_M)
        right = (u - cam.cx_px) * z / cam.fx_px
        rng = math.hypot(z, right)
        if rng > cam.range_m:
            z, right, rng = z * cam.range_m / rng, right * cam.range_m / rng, cam.range_m
        fwd, left = z, -right
        out.append(PersonMeasurement(
            row=int(r), local=int(obs.tracks[r]),
            xy=np.array([px + c * fwd - s * left, py + s * fwd + c * left]),
            cov=ray_covariance(rng, yaw + math.atan2(left, fwd)), app=colors[i], range_m=rng,
            conf=float(obs.confs[r])))
    return out
