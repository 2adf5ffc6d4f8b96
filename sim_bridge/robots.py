"""Robots with a forward-looking pinhole camera: parked (scenarios 1-2) or on patrol (3)."""

from __future__ import annotations

import numpy as np

from sim_bridge import scalar
from sim_bridge.layout import Layout, RobotPlacement
from sim_bridge.planner import OccupancyGrid, point_at, polyline_length
from swarm.observation import CameraModel

DT_S = 0.1
# Pan range of a patrolling robot's camera head about its watch direction, and its pan speed.
PAN_LIMIT_RAD = float(np.radians(70.0))
PAN_RATE_RAD_S = float(np.radians(60.0))
ROBOT_RADIUS_M = 0.3
ROBOT_HEIGHT_M = 1.2
# A 640 x 480 camera with an 100 degree horizontal field of view on a 1.4 m mast.
DEFAULT_CAMERA = CameraModel(
    fx_px=320.0 / np.tan(np.radians(50.0)), fy_px=320.0 / np.tan(np.radians(50.0)),
    cx_px=320.0, cy_px=240.0, width_px=640, height_px=480, mount_height_m=1.4, range_m=16.0)


class Robot:
    """Pose of one robot; ``pose`` is the camera's position and yaw in the world."""

    def __init__(self, placement: RobotPlacement, layout: Layout, moving: bool,
                 grid: OccupancyGrid | None, rng: np.random.Generator,
                 camera: CameraModel = DEFAULT_CAMERA) -> None:
        self.id = placement.id
        self.camera = camera
        self.moving = moving
        self.rng = rng
        # A patrolling robot keeps its camera on the part of the floor it is there to watch
        # (by default a point 5 m ahead of its parking pose).
        px, py, pyaw = placement.pose
        self.watch_xy = np.asarray(
            placement.watch if placement.watch is not None
            else (px + 5.0 * np.cos(pyaw), py + 5.0 * np.sin(pyaw)), dtype=np.float64)
        self.xy = np.asarray(placement.pose[:2], dtype=np.float64)
        self.yaw = float(placement.pose[2])
        if moving:
            if grid is None:
                raise ValueError("a moving robot needs an occupancy grid to plan its patrol")
            self.route = patrol_route(placement.patrol, grid)
            self.cum = polyline_length(self.route)
            self.s = float(rng.uniform(0.0, self.cum[-1]))
            self.speed = float(rng.uniform(0.35, 0.6))
            self.sweep_phase = float(rng.uniform(0.0, 2 * np.pi))
            self.wait_s = 0.0
            self.lost_s = np.inf
            self.target_xy: np.ndarray | None = None
            p, _ = point_at(self.route, self.cum, self.s)
            self.xy = p
            self.yaw = self._watch_yaw()

    def _watch_yaw(self) -> float:
        v = self.watch_xy - self.xy
        # Without a worker in sight the camera pans slowly about its watch direction.
        return float(np.arctan2(v[1], v[0]) + 0.3 * np.sin(self.sweep_phase))

    def _update_moving_pose(self) -> None:
        p, _ = point_at(self.route, self.cum, self.s)
        self.xy = p
        desired = self._watch_yaw()
        if self.target_xy is not None and self.lost_s < 1.0:
            # Pan-tilt head: keep the worker it is tracking in view, within reach of the mount.
            v = self.target_xy - p
            off = _wrap(float(np.arctan2(v[1], v[0])) - desired)
            desired = desired + scalar.clip(off, -PAN_LIMIT_RAD, PAN_LIMIT_RAD)
        turn = scalar.clip(_wrap(desired - self.yaw), -PAN_RATE_RAD_S * DT_S,
                           PAN_RATE_RAD_S * DT_S)
        self.yaw = _wrap(self.yaw + turn)

    def track(self, target_xy: np.ndarray | None) -> None:
        """Tell the robot where the worker it saw in its last frame stands (None: not seen)."""
        if not self.moving:
            return
        if target_xy is None:
            self.lost_s += DT_S
        else:
            self.target_xy = np.asarray(target_xy, dtype=np.float64)
            self.lost_s = 0.0

    def step(self) -> None:
        if not self.moving:
            return
        self.sweep_phase += 2 * np.pi * DT_S / 14.0
        if self.wait_s > 0:
            self.wait_s -= DT_S
        else:
            self.s += self.speed * DT_S
            if self.rng.random() < 0.004:
                self.wait_s = float(self.rng.uniform(1.0, 4.0))
            if self.s >= self.cum[-1]:
                self.s -= self.cum[-1]
        self._update_moving_pose()

    @property
    def pose(self) -> np.ndarray:
        return np.array([self.xy[0], self.xy[1], self.yaw], dtype=np.float64)

    def footprint(self) -> np.ndarray:
        r = ROBOT_RADIUS_M
        return self.xy + np.array([[-r, -r], [r, -r], [r, r], [-r, r]])


def patrol_route(waypoints: tuple[tuple[float, float], ...], grid: OccupancyGrid) -> np.ndarray:
    """Closed collision-free loop through the waypoints, as one polyline ending at its start."""
    legs = []
    pts = [np.asarray(w, dtype=np.float64) for w in waypoints]
    for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
        a_free = grid.center(grid.nearest_free(a))
        b_free = grid.center(grid.nearest_free(b))
        leg = grid.shortest_path(a_free, b_free)
        legs.append(leg if not legs else leg[1:])
    return np.vstack(legs)


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)
