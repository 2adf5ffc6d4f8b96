"""What one robot's camera-and-detector node reports for one frame.

This is the in-memory twin of the wire message ``swarm/<fleet>/sim/<robot>/frame`` (docs/wire.md):
the simulated bridge produces it, a user's own detector produces it, the graph builder consumes
it. Arrays are struct-of-arrays over the M detections of the frame so that one frame converts to
and from the wire without per-detection objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swarm.classes import NUM_KEYPOINTS


@dataclass(frozen=True)
class CameraModel:
    """A forward-looking pinhole camera on a robot (optical axis horizontal, no roll)."""

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int
    height_px: int
    # Height of the optical centre above the floor: with a flat floor it turns a box's bottom
    # row into a range, which is how a monocular robot places what it sees on the floor plane.
    mount_height_m: float
    # Beyond this the detector reports nothing (resolution limit of a YOLO-class model).
    range_m: float

    @property
    def hfov_rad(self) -> float:
        return float(2.0 * np.arctan2(self.width_px / 2.0, self.fx_px))

    def as_array(self) -> np.ndarray:
        return np.array(
            [self.fx_px, self.fy_px, self.cx_px, self.cy_px, self.width_px, self.height_px,
             self.mount_height_m, self.range_m],
            dtype=np.float32,
        )

    @classmethod
    def from_array(cls, a: np.ndarray) -> CameraModel:
        a = np.asarray(a, dtype=np.float64)
        return cls(float(a[0]), float(a[1]), float(a[2]), float(a[3]), int(a[4]), int(a[5]),
                   float(a[6]), float(a[7]))


def _empty(shape: tuple[int, ...], dtype: type) -> np.ndarray:
    return np.zeros(shape, dtype=dtype)


@dataclass
class FrameObservation:
    """One robot, one frame: detections, keypoints, pose and visibility.

    Shapes (M detections, K humans with keypoints):
      classes (M,) int64, boxes_px (M, 4) float32 as x1, y1, x2, y2, confs (M,) float32,
      tracks (M,) int64 (persons: the camera's own detection/track id, frame-local in the
      simulator's default anonymous mode, the true worker id with oracle ids; -1 for objects),
      colors (M, 3) float32 mean RGB of the box in [0, 1],
      keypoints {track id of a person row: (17, 3) float32 as x_px, y_px, confidence}.
    """

    robot: str
    frame: int
    t_s: float
    # Robot pose on the floor, world frame (x_m, y_m, yaw_rad): from the robot's localisation.
    pose: np.ndarray
    camera: CameraModel
    classes: np.ndarray = field(default_factory=lambda: _empty((0,), np.int64))
    boxes_px: np.ndarray = field(default_factory=lambda: _empty((0, 4), np.float32))
    confs: np.ndarray = field(default_factory=lambda: _empty((0,), np.float32))
    tracks: np.ndarray = field(default_factory=lambda: _empty((0,), np.int64))
    colors: np.ndarray = field(default_factory=lambda: _empty((0, 3), np.float32))
    keypoints: dict[int, np.ndarray] = field(default_factory=dict)
    # Visibility ratio (docs/world.md): share of the layout's objects of interest plus the
    # humans that this robot detects in this frame, in [0, 1].
    visibility: float = 0.0
    # The camera image the detections were made in (H, W, 3) BGR uint8, when the producer has
    # one in memory (a rendering simulator); never on the wire or on disk. Appearance feature
    # extractors (swarm.appearance) read their box crops from it.
    image: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        m = len(self.classes)
        for name, arr, shape in (
            ("boxes_px", self.boxes_px, (m, 4)),
            ("confs", self.confs, (m,)),
            ("tracks", self.tracks, (m,)),
            ("colors", self.colors, (m, 3)),
        ):
            if arr.shape != shape:
                raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
        if self.image is not None and (self.image.ndim != 3 or self.image.shape[2] != 3):
            raise ValueError(f"image has shape {self.image.shape}, expected (H, W, 3)")
        for hid, kp in self.keypoints.items():
            if kp.shape != (NUM_KEYPOINTS, 3):
                raise ValueError(f"keypoints of human {hid} have shape {kp.shape}")

    def humans(self) -> list[int]:
        """Track ids of the persons detected in this frame, sorted."""
        return sorted(int(h) for h in self.tracks[self.classes == 0])
