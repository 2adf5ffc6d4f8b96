"""Robots beyond a layout's hand-placed ones, by a greedy coverage search.

A layout places a few robots by hand (six in ``default``). A fleet of N robots keeps those
and adds N - 6 more, one at a time, each at the parking pose that adds the most coverage of
where workers are: the stations' work points (weight :data:`STATION_WEIGHT`) and the floor
the workers walk on (a lattice of the walkable cells, weight 1). A point counts as covered by
a pose when it lies within :data:`USEFUL_RANGE_M` inside the camera's horizontal field of
view with a clear line of sight past the walls and furniture; a point seen by ``c`` robots
already adds ``1 / (1 + c)`` (diminishing returns: the search spreads the fleet rather than
piling it on one station). Each added robot patrols a short side-step loop next to its pose
(scenario 3 moves robots, the others park them).

The search is deterministic (a pure function of the layout and N, no random draws) and uses
the layout's full obstacles whatever the scenario, so that ``swarm sim --robots N`` and every
process of ``swarm demo --robots N`` place the same fleet in every scenario.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from sim_bridge.layout import Layout, RobotPlacement
from sim_bridge.occlusion import Occluders, line_of_sight
from sim_bridge.planner import OccupancyGrid
from sim_bridge.robots import DEFAULT_CAMERA, ROBOT_RADIUS_M
from swarm.observation import CameraModel

log = logging.getLogger(__name__)

MAX_ROBOTS = 32
USEFUL_RANGE_M = 10.0
STATION_WEIGHT = 3.0
CANDIDATE_STEP_M = 0.6
FLOOR_STEP_M = 1.5
YAWS = 16
MIN_SPACING_M = 1.2
PATROL_STEP_M = 1.0
TARGET_Z_M = 1.0  # a worker's torso


def place_robots(layout: Layout, n: int, camera: CameraModel = DEFAULT_CAMERA,
                 walk_clearance_m: float = 0.35) -> Layout:
    """``layout`` with ``n`` robot placements: its own first, then the greedy search's."""
    if not 1 <= n <= MAX_ROBOTS:
        raise ValueError(f"1..{MAX_ROBOTS} robots, asked for {n}")
    if n <= len(layout.robots):
        return layout
    walls = [o.footprint() for o in layout.obstacles]
    furniture = [o.footprint() for o in layout.objects]
    robot_grid = OccupancyGrid(layout.floor_m, walls + furniture, ROBOT_RADIUS_M + 0.15)
    walk_grid = OccupancyGrid(layout.floor_m, walls + furniture, walk_clearance_m)
    occ = Occluders.from_polygons(
        walls + furniture, [o.height_m for o in layout.obstacles] +
        [o.z_m + o.size_m[2] for o in layout.objects],
        [-1] * len(walls) + list(range(len(layout.objects))))
    targets, weights = _targets(layout, walk_grid)
    cands = _candidates(layout, robot_grid)
    seen = _seen(cands, targets, occ, camera)  # (C, Y, T)
    yaws = np.linspace(-np.pi, np.pi, YAWS, endpoint=False)
    placed = [np.asarray(r.pose, dtype=np.float64) for r in layout.robots]
    cover = np.zeros(len(targets))
    for p in placed:
        cover += _seen(p[None, :2], targets, occ, camera, yaws=np.array([p[2]]))[0, 0]
    robots = list(layout.robots)
    taken = set()
    for k in range(len(layout.robots), n):
        far = np.min(np.linalg.norm(cands[:, None] - np.array([p[:2] for p in placed])[None],
                                    axis=-1), axis=1) >= MIN_SPACING_M
        gain = (seen * (weights / (1.0 + cover))[None, None, :]).sum(axis=-1)  # (C, Y)
        gain[~far] = -1.0
        gain[list(taken)] = -1.0
        c, y = np.unravel_index(int(np.argmax(gain)), gain.shape)
        if gain[c, y] < 0:
            raise ValueError(f"layout {layout.name!r}: no free parking pose for robot {k + 1}")
        xy, yaw = cands[c], float(yaws[y])
        taken.add(int(c))
        cover += seen[c, y]
        placed.append(np.array([xy[0], xy[1], yaw]))
        pose = (round(float(xy[0]), 2), round(float(xy[1]), 2), yaw)
        robots.append(RobotPlacement(f"r{k + 1}", pose, _patrol(xy, yaw, robot_grid)))
    covered = float((weights * (cover > 0)).sum() / weights.sum())
    log.info("layout %s: %d robots (%d placed by the coverage search), %.0f %% of the "
             "weighted worker points in view", layout.name, n, n - len(layout.robots),
             100 * covered)
    return replace(layout, robots=tuple(robots))


def _targets(layout: Layout, walk: OccupancyGrid) -> tuple[np.ndarray, np.ndarray]:
    work = np.array([p for s in layout.stations for p in s.work_points], dtype=np.float64)
    xs = np.arange(FLOOR_STEP_M / 2, layout.floor_m[0], FLOOR_STEP_M)
    ys = np.arange(FLOOR_STEP_M / 2, layout.floor_m[1], FLOOR_STEP_M)
    floor = np.array([(x, y) for x in xs for y in ys if walk.is_free((x, y))], dtype=np.float64)
    pts = np.vstack([work, floor.reshape(-1, 2)])
    w = np.concatenate([np.full(len(work), STATION_WEIGHT), np.ones(len(floor))])
    return pts, w


def _candidates(layout: Layout, grid: OccupancyGrid) -> np.ndarray:
    xs = np.arange(CANDIDATE_STEP_M / 2, layout.floor_m[0], CANDIDATE_STEP_M)
    ys = np.arange(CANDIDATE_STEP_M / 2, layout.floor_m[1], CANDIDATE_STEP_M)
    pts = [(x, y) for x in xs for y in ys
           if grid.is_free((x, y)) and _patrol_leg(np.array([x, y]), 0.0, grid) is not None]
    return np.array(pts, dtype=np.float64)


def _seen(xy: np.ndarray, targets: np.ndarray, occ: Occluders, camera: CameraModel,
          yaws: np.ndarray | None = None) -> np.ndarray:
    """(C, Y, T) float: target t in view of a camera at xy[c] looking along yaws[y]."""
    if yaws is None:
        yaws = np.linspace(-np.pi, np.pi, YAWS, endpoint=False)
    half_fov = float(np.arctan2(camera.width_px / 2, camera.fx_px)) * 0.9  # margin at the edge
    t3 = np.c_[targets, np.full(len(targets), TARGET_Z_M)]
    owners = np.full(len(targets), -2, dtype=np.int64)
    out = np.zeros((len(xy), len(yaws), len(targets)))
    for c, p in enumerate(xy):
        d = targets - p
        dist = np.hypot(d[:, 0], d[:, 1])
        ok = (dist > 0.5) & (dist <= min(USEFUL_RANGE_M, camera.range_m))
        if ok.any():
            eye = np.array([p[0], p[1], camera.mount_height_m])
            ok[ok] = line_of_sight(eye, t3[ok], owners[ok], occ)
        bearing = np.arctan2(d[:, 1], d[:, 0])
        off = np.abs((bearing[None, :] - yaws[:, None] + np.pi) % (2 * np.pi) - np.pi)
        out[c] = (off <= half_fov) & ok[None, :]
    return out


def _patrol_leg(xy: np.ndarray, yaw: float, grid: OccupancyGrid) -> np.ndarray | None:
    """The end of a free step of PATROL_STEP_M from xy, as square to the view direction as
    the floor allows (one of YAWS directions about ``yaw``), or None."""
    steps = np.arange(YAWS) * (2 * np.pi / YAWS)
    order = np.argsort(np.abs(np.abs(np.cos(steps))), kind="stable")  # across the view first
    for a in yaw + steps[order]:
        end = xy + PATROL_STEP_M * np.array([np.cos(a), np.sin(a)])
        if grid.is_free(end) and grid.segment_free(xy, end):
            return end
    return None


def _patrol(xy: np.ndarray, yaw: float, grid: OccupancyGrid) -> tuple[tuple[float, float], ...]:
    end = _patrol_leg(xy, yaw, grid)
    if end is None:  # pragma: no cover - candidates are only poses with a free side step
        raise ValueError(f"no patrol step from {tuple(xy)}")
    return ((float(xy[0]), float(xy[1])), (float(end[0]), float(end[1])))
