"""Workers who go from station to station the way people on a shop floor do.

A worker follows a workflow (the next station depends on the current one and on the task at
hand, with randomness), dwells at a station for a station-dependent time while moving between
its work points, walks along a planned collision-free path at a human pace with speed changes
and sideways drift, now and then stops on the way or changes their mind. The label of a frame is
the station the worker is heading to, or working at.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim_bridge import scalar
from sim_bridge.catalog import CLOTHING_COLORS
from sim_bridge.layout import Layout
from sim_bridge.planner import OccupancyGrid, point_at, polyline_length
from sim_bridge.scenarios import ScenarioConfig
from sim_bridge.skeleton import Posture, world_keypoints

DT_S = 0.1
# Posture while working at each station (storage, workstation, assembly, manufacturing).
WORK_POSTURES = {0: (Posture.BEND, Posture.STAND), 1: (Posture.SIT, Posture.STAND),
                 2: (Posture.REACH,), 3: (Posture.REACH_HIGH, Posture.REACH, Posture.STAND)}
TASK_SWITCH_PROB = 0.2


@dataclass
class HumanState:
    """What the world knows of one worker at one instant (read by cameras and ground truth)."""

    id: int
    color: tuple[float, float, float]
    height_m: float
    xy: np.ndarray
    body_yaw: float
    head_yaw: float
    speed_mps: float
    posture: Posture
    label: int
    walking: bool
    keypoints: np.ndarray = field(default_factory=lambda: np.zeros((17, 3)))
    # Index into CLOTHING_COLORS of what the worker wears (the renderer paints it); by default
    # the colour of the id, the same for everyone in a same-clothes world.
    clothing: int | None = None

    @property
    def clothing_index(self) -> int:
        return clothing_of(self.id) if self.clothing is None else int(self.clothing)


class Human:
    """One worker's behaviour; ``step()`` advances it by one 10 Hz frame."""

    def __init__(self, human_id: int, layout: Layout, grid: OccupancyGrid,
                 fields: list[np.ndarray], scenario: ScenarioConfig,
                 rng: np.random.Generator, clothing: int | None = None) -> None:
        self.id = human_id
        self.layout = layout
        self.grid = grid
        self.fields = fields
        self.cfg = scenario
        self.rng = rng
        # The colour follows the id unless given (same_clothes: everyone wears one colour).
        self.clothing = clothing_of(human_id) if clothing is None else int(clothing)
        name, color = CLOTHING_COLORS[self.clothing]
        self.color_name, self.color = name, color
        self.height_m = float(np.clip(rng.normal(1.74, 0.08), 1.55, 1.95))
        self.task = self._draw_task()
        # Start dwelling at a random station with part of the dwell already done.
        self.station = int(rng.integers(len(layout.stations)))
        self.target = self.station
        self.xy = np.asarray(layout.stations[self.station].work_spot, dtype=np.float64).copy()
        self.xy += rng.normal(0.0, 0.1, 2)
        self.body_yaw = float(rng.uniform(-np.pi, np.pi))
        self.head_yaw = self.body_yaw
        self.speed = 0.0
        self.phase = float(rng.uniform(0, 2 * np.pi))
        self.work_phase = float(rng.uniform(0, 2 * np.pi))
        self.mode = "dwell"
        self.dwell_left = self._draw_dwell(self.station) * float(rng.uniform(0.1, 1.0))
        self.posture = self._work_posture()
        self._start_work_move()
        self.lat = 0.0
        self.lat_rate = 0.0
        self.v_nominal = 1.2
        self.speed_noise = 0.0
        self.glance = 0.0
        self.others: list[Human] = []

    # ---- drawing random behaviour -------------------------------------------------------
    def _draw_task(self) -> int:
        w = np.array([wf.weight for wf in self.layout.workflows])
        return int(self.rng.choice(len(w), p=w / w.sum()))

    def _draw_dwell(self, station: int) -> float:
        lo, hi = self.layout.dwell_s[station]
        return float(self.rng.uniform(lo, hi))

    def _next_station(self, exclude: tuple[int, ...] = ()) -> int:
        p = self.layout.workflows[self.task].transitions[self.station].copy()
        for e in exclude:
            p[e] = 0.0
        if p.sum() <= 0:
            p = np.ones_like(p)
            for e in exclude:
                p[e] = 0.0
        return int(self.rng.choice(len(p), p=p / p.sum()))

    def _work_posture(self) -> Posture:
        options = WORK_POSTURES[self.station]
        return options[int(self.rng.integers(len(options)))]

    # ---- dwelling -------------------------------------------------------------------------
    def _start_work_move(self) -> None:
        pts = self.layout.stations[self.station].work_points
        self.work_goal = np.asarray(pts[int(self.rng.integers(len(pts)))], dtype=np.float64)
        self.work_hold = float(self.rng.uniform(0.8, 3.0))

    def _face_station(self) -> float:
        objs = self.layout.stations[self.station].objects
        d = [np.linalg.norm(np.asarray(o.xy) - self.xy) for o in objs]
        o = objs[int(np.argmin(d))]
        v = np.asarray(o.xy) - self.xy
        return float(np.arctan2(v[1], v[0]))

    def _dwell_step(self) -> None:
        self.dwell_left -= DT_S
        to_goal = self.work_goal - self.xy
        dist = float(np.linalg.norm(to_goal))
        if dist > 0.1:
            # Step over to another work point at an unhurried pace.
            step = min(dist, 0.7 * DT_S)
            nxt = self.xy + to_goal / dist * step
            if self.grid.is_free(nxt) or not self.grid.is_free(self.xy):
                self.xy = nxt
            else:
                self.work_goal = self.xy.copy()
            self.speed = step / DT_S
            self.posture = Posture.WALK
            self._turn_towards(float(np.arctan2(to_goal[1], to_goal[0])), 2.5)
        else:
            self.speed = 0.0
            if self.posture is Posture.WALK:
                self.posture = self._work_posture()
            self._turn_towards(self._face_station(), 2.0)
            self.work_hold -= DT_S
            if self.work_hold <= 0:
                self._start_work_move()
                self.posture = self._work_posture()
        self.work_phase += DT_S * 1.6
        self.head_yaw = self.body_yaw + 0.3 * np.sin(self.work_phase * 0.37)
        if self.dwell_left <= 0:
            self._leave()

    def _leave(self) -> None:
        if self.rng.random() < TASK_SWITCH_PROB:
            self.task = self._draw_task()
        origin = self.station
        self.target = self._next_station(exclude=(origin,))
        self._plan(self.target, detour=bool(self.rng.random() < self.cfg.detour_prob))
        self.v_nominal = float(self.rng.uniform(0.9, 1.5))
        self.mode = "walk"
        self.pause_at = (float(self.rng.uniform(0.2, 0.8)) * self.path_len
                         if self.rng.random() < self.cfg.pause_prob else np.inf)
        self.mind_at = (float(self.rng.uniform(0.15, 0.6)) * self.path_len
                        if self.rng.random() < self.cfg.change_mind_prob else np.inf)

    # ---- walking --------------------------------------------------------------------------
    def _plan(self, target: int, detour: bool = False) -> None:
        goal = self.layout.stations[target].work_spot
        via = self._pick_via(target) if detour else None
        if via is None:
            self.path = self.grid.path_from_field(self.fields[target], self.xy, goal)
        else:
            first = self.grid.shortest_path(self.xy, via)
            second = self.grid.path_from_field(self.fields[target], via, goal)
            self.path = np.vstack([first, second[1:]])
        self.cum = polyline_length(self.path)
        self.path_len = float(self.cum[-1])
        self.s = 0.0
        # The new path starts where the worker stands: no drift to carry over.
        self.lat = 0.0
        self.lat_rate = 0.0

    def _pick_via(self, target: int) -> np.ndarray | None:
        """A free point off the direct route that costs at most 60% extra walking."""
        field = self.fields[target]
        direct = field[self.grid.cell(self.xy)]
        W, H = self.layout.floor_m
        for _ in range(30):
            p = self.rng.uniform([0.5, 0.5], [W - 0.5, H - 0.5])
            c = self.grid.cell(p)
            if self.grid.blocked[c] or not np.isfinite(field[c]):
                continue
            away = float(np.linalg.norm(p - self.xy))
            if away < 2.0 or field[c] < 2.0:
                continue
            if away * 1.15 + field[c] <= 1.6 * direct:
                return self.grid.center(c)
        return None

    def _walk_step(self) -> None:
        if self.s >= self.mind_at:
            # Change of mind: head for another station from here (never back into the same one).
            self.mind_at = np.inf
            self.target = self._next_station(exclude=(self.target,))
            self._plan(self.target)
            self.pause_at = np.inf
        if self.s >= self.pause_at:
            self.pause_at = np.inf
            self.mode = "pause"
            self.pause_left = float(self.rng.uniform(0.8, 3.0))
            return
        remaining = self.path_len - self.s
        self.speed_noise += -self.speed_noise * DT_S / 1.5 + 0.08 * np.sqrt(DT_S) * \
            self.rng.normal()
        v_target = self.v_nominal * (1.0 + self.speed_noise)
        v_target = min(v_target, max(0.35, 1.1 * remaining))
        if self._someone_ahead():
            v_target *= 0.4
        self.speed += (v_target - self.speed) * min(1.0, DT_S / 0.45)
        self.s = min(self.path_len, self.s + self.speed * DT_S)
        p, tangent = point_at(self.path, self.cum, self.s)
        # Sideways drift, tapered to zero at both ends of the path, never into an obstacle. The
        # drift's rate is itself a slow random process, so the walk sways rather than jitters.
        self.lat_rate += -self.lat_rate * DT_S / 0.8 + \
            self.cfg.wobble_m * 0.9 * np.sqrt(DT_S) * self.rng.normal()
        self.lat += (self.lat_rate - self.lat / 2.5) * DT_S
        taper = min(1.0, self.s / 1.0, remaining / 1.0)
        normal = np.array([-tangent[1], tangent[0]])
        cand = p + normal * self.lat * taper
        if not self.grid.is_free(cand):
            self.lat *= 0.5
            cand = p
        # Never faster than the gait allows, whatever the drift did.
        step = cand - self.xy
        limit = max(self.speed, 0.3) * DT_S * 1.4
        n = float(np.linalg.norm(step))
        self.xy = self.xy + (step * (limit / n) if n > limit else step)
        self.posture = Posture.WALK
        self.phase += 2 * np.pi * (0.8 + 0.45 * self.speed) * DT_S / 2.0
        heading = float(np.arctan2(tangent[1], tangent[0]))
        self._turn_towards(heading, 3.0)
        # People look ahead along the path, towards where they are going next.
        look, _ = point_at(self.path, self.cum, self.s + 2.5)
        v = look - self.xy
        look_yaw = float(np.arctan2(v[1], v[0])) if np.linalg.norm(v) > 0.2 else heading
        self.glance += -self.glance * DT_S / 1.0 + 0.25 * np.sqrt(DT_S) * self.rng.normal()
        self.head_yaw = self.body_yaw + _clip_angle(_wrap(look_yaw - self.body_yaw), 0.8) + \
            self.glance
        if remaining < 0.15:
            self._arrive()

    def _pause_step(self) -> None:
        self.pause_left -= DT_S
        self.speed *= 0.5
        self.posture = Posture.STAND
        self.glance += -self.glance * DT_S / 0.8 + 0.6 * np.sqrt(DT_S) * self.rng.normal()
        self.head_yaw = self.body_yaw + np.clip(self.glance, -1.2, 1.2)
        if self.pause_left <= 0:
            self.mode = "walk"

    def _arrive(self) -> None:
        self.station = self.target
        self.mode = "dwell"
        self.dwell_left = self._draw_dwell(self.station)
        self.speed = 0.0
        self._start_work_move()
        self.posture = self._work_posture()

    def _someone_ahead(self) -> bool:
        f = np.array([np.cos(self.body_yaw), np.sin(self.body_yaw)])
        for o in self.others:
            d = o.xy - self.xy
            dist = float(np.linalg.norm(d))
            if 0.0 < dist < 1.0 and float(d @ f) > 0.3 * dist:
                return True
        return False

    def _turn_towards(self, yaw: float, rate_rad_s: float) -> None:
        self.body_yaw = _wrap(self.body_yaw + _clip_angle(_wrap(yaw - self.body_yaw),
                                                          rate_rad_s * DT_S))

    # ---- public ---------------------------------------------------------------------------
    def step(self) -> None:
        if self.mode == "dwell":
            self._dwell_step()
        elif self.mode == "walk":
            self._walk_step()
        else:
            self._pause_step()

    def state(self) -> HumanState:
        kp = world_keypoints(self.xy, self.body_yaw, self.head_yaw, self.height_m,
                             self.posture, self.phase, self.speed, self.work_phase)
        return HumanState(
            id=self.id, color=self.color, height_m=self.height_m, xy=self.xy.copy(),
            body_yaw=self.body_yaw, head_yaw=float(self.head_yaw), speed_mps=self.speed,
            posture=self.posture, label=self.target, walking=self.mode != "dwell",
            keypoints=kp, clothing=self.clothing)


def clothing_of(human_id: int) -> int:
    """The CLOTHING_COLORS index a worker of this id wears by default (id = index + 1)."""
    return (int(human_id) - 1) % len(CLOTHING_COLORS)


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _clip_angle(a: float, limit: float) -> float:
    return scalar.clip(a, -limit, limit)
