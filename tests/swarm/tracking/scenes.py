"""Scripted scenes for the tracker and the fleet ids: workers on given paths, robots with a
fixed (wrongly reported) pose, person boxes projected through the pinhole model that
swarm.geometry inverts. No simulator: each scene states exactly what happens."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from swarm.observation import CameraModel, FrameObservation
from swarm.tracking import RobotIdentity

CAM = CameraModel(fx_px=268.5, fy_px=268.5, cx_px=320.0, cy_px=240.0, width_px=640,
                  height_px=480, mount_height_m=1.4, range_m=16.0)
RED, BLUE, GREEN = (0.85, 0.15, 0.15), (0.15, 0.30, 0.85), (0.20, 0.70, 0.25)
GREY = (0.5, 0.5, 0.5)


@dataclass
class Worker:
    id: int
    path: Callable[[int], tuple[float, float] | None]  # frame -> floor xy, None: not in hall
    color: tuple[float, float, float]


@dataclass
class Robot:
    id: str
    pose: tuple[float, float, float]  # true x, y, yaw
    pose_error: tuple[float, float, float] = (0.0, 0.0, 0.0)  # added to the reported pose
    blind: Callable[[int, int], bool] = lambda frame, worker: False  # occluded


def project(robot: Robot, xy: tuple[float, float]) -> np.ndarray | None:
    """The box (4,) of a 1.75 m worker standing at ``xy``, None when out of view."""
    px, py, yaw = robot.pose
    dx, dy = xy[0] - px, xy[1] - py
    fwd = np.cos(yaw) * dx + np.sin(yaw) * dy
    left = -np.sin(yaw) * dx + np.cos(yaw) * dy
    if fwd < 0.5 or np.hypot(fwd, left) > CAM.range_m - 0.5:
        return None
    u = CAM.cx_px - CAM.fx_px * left / fwd
    v_bottom = CAM.cy_px + CAM.fy_px * CAM.mount_height_m / fwd
    h = CAM.fy_px * 1.75 / fwd
    w = CAM.fx_px * 0.5 / fwd
    if not 0 <= u <= CAM.width_px or v_bottom > CAM.height_px:
        return None
    return np.array([u - w / 2, v_bottom - h, u + w / 2, v_bottom], dtype=np.float32)


def observe(robot: Robot, workers: list[Worker], frame: int,
            rng: np.random.Generator) -> tuple[FrameObservation, list[int]]:
    """The robot's anonymous frame (persons only; local ids by left edge) and the true worker
    of each detection row."""
    boxes, colors, truth = [], [], []
    for w in workers:
        xy = w.path(frame)
        if xy is None or robot.blind(frame, w.id):
            continue
        b = project(robot, xy)
        if b is None:
            continue
        boxes.append(b + rng.normal(0, 1.0, 4).astype(np.float32))
        colors.append(np.clip(np.asarray(w.color) + rng.normal(0, 0.05, 3), 0, 1))
        truth.append(w.id)
    order = np.argsort([b[0] for b in boxes], kind="stable")
    m = len(boxes)
    reported = np.asarray(robot.pose) + np.asarray(robot.pose_error)
    obs = FrameObservation(
        robot=robot.id, frame=frame, t_s=frame / 10.0, pose=reported, camera=CAM,
        classes=np.zeros(m, np.int64),
        boxes_px=np.asarray([boxes[i] for i in order], np.float32).reshape(m, 4),
        confs=np.full(m, 0.9, np.float32), tracks=np.arange(m, dtype=np.int64),
        colors=np.asarray([colors[i] for i in order], np.float32).reshape(m, 3))
    return obs, [truth[i] for i in order]


@dataclass
class SceneRun:
    """names[robot][frame] = {true worker: fleet id} of what that robot detected."""

    names: dict[str, list[dict[int, int]]]

    def ids_of(self, worker: int, robot: str | None = None, settle: int = 5) -> set[int]:
        """The ids the robots gave ``worker``, from ``settle`` frames after anyone first saw it
        (robots that mint in the same frame need a few frames to merge)."""
        robots = [robot] if robot else list(self.names)
        first = min((k for fs in self.names.values() for k, f in enumerate(fs) if worker in f),
                    default=0)
        return {f[worker] for r in robots for k, f in enumerate(self.names[r])
                if worker in f and k >= first + settle}

    def majority_share(self, worker: int, settle: int = 5) -> float:
        """Share of the robot-frames seeing ``worker`` (after settling) that use its most used
        id: 1.0 when the worker kept one name everywhere."""
        first = min((k for fs in self.names.values() for k, f in enumerate(fs) if worker in f),
                    default=0)
        used = [f[worker] for fs in self.names.values() for k, f in enumerate(fs)
                if worker in f and k >= first + settle]
        if not used:
            return 0.0
        return max(used.count(h) for h in set(used)) / len(used)

    def main_id(self, worker: int, robot: str, settle: int = 5) -> int | None:
        """The id ``robot`` used most for ``worker`` (after settling)."""
        first = min((k for fs in self.names.values() for k, f in enumerate(fs) if worker in f),
                    default=0)
        used = [f[worker] for k, f in enumerate(self.names[robot])
                if worker in f and k >= first + settle]
        return max(set(used), key=used.count) if used else None

    def agreement(self, settle: int = 5) -> float:
        """Share of (frame, worker) seen by 2+ robots on which they all use one id, from
        ``settle`` frames after the worker was first seen."""
        agree = total = 0
        frames = len(next(iter(self.names.values())))
        first: dict[int, int] = {}
        for k in range(frames):
            by: dict[int, list[int]] = {}
            for r in self.names:
                for w, h in self.names[r][k].items():
                    by.setdefault(w, []).append(h)
                    first.setdefault(w, k)
            for w, hs in by.items():
                if len(hs) >= 2 and k >= first[w] + settle:
                    total += 1
                    agree += len(set(hs)) == 1
        return agree / total if total else 1.0


def run_scene(robots: list[Robot], workers: list[Worker], frames: int, seed: int = 0,
              alive: Callable[[str, int], bool] = lambda r, k: True,
              drop: float = 0.0, naming: str = "replica") -> SceneRun:
    """Every robot identifies its frames (fleet ids by ``naming``); reports reach the others
    for their next frame, each robot's reports of a frame lost for each receiver with
    probability ``drop``."""
    rng = np.random.default_rng(seed)
    loss = np.random.default_rng(seed + 1)
    ident = {r.id: RobotIdentity(r.id, naming=naming) for r in robots}
    names: dict[str, list[dict[int, int]]] = {r.id: [] for r in robots}
    for k in range(frames):
        reports = []
        for r in robots:
            if not alive(r.id, k):
                names[r.id].append({})
                continue
            obs, truth = observe(r, workers, k, rng)
            idf = ident[r.id].process(obs)
            row_of = {row: h for h, row in idf.rows.items()}
            names[r.id].append({w: row_of[i] for i, w in enumerate(truth)})
            reports.extend(idf.reports)
        for r in robots:
            if alive(r.id, k):
                senders = {rep.robot for rep in reports}
                lost = {j for j in senders if loss.random() < drop}
                ident[r.id].receive([rep for rep in reports if rep.robot not in lost])
    return SceneRun(names)


def line(a: tuple[float, float], b: tuple[float, float], frames: int,
         start: int = 0) -> Callable[[int], tuple[float, float] | None]:
    """From a to b over ``frames`` frames starting at ``start``, then standing at b."""
    def at(k: int) -> tuple[float, float] | None:
        if k < start:
            return None
        s = min(1.0, (k - start) / frames)
        return (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]))
    return at
