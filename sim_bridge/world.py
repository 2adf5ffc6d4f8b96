"""The simulated factory: a layout, workers, robots and their detectors, stepped at 10 Hz.

``World(...).reset(seed=...)`` starts an episode (Gymnasium habit); each ``step()`` returns one
``WorldFrame``: every robot's FrameObservation and the ground truth. One seed reaches every
random generator through ``np.random.SeedSequence``: workers, robots and each robot's detector
draw from their own streams, so adding a robot does not change what the workers do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_bridge.detector import DetectorConfig, GeometricDetector
from sim_bridge.humans import DT_S, Human, HumanState
from sim_bridge.layout import Layout, load_layout
from sim_bridge.occlusion import Occluders
from sim_bridge.planner import OccupancyGrid
from sim_bridge.robots import ROBOT_HEIGHT_M, ROBOT_RADIUS_M, Robot
from sim_bridge.scenarios import ScenarioConfig, scenario_config
from swarm.observation import FrameObservation

FPS = 10.0
HUMAN_RADIUS_M = 0.25
# Clearance kept by planned walks from furniture and racks (a shoulder's half-width and a bit).
WALK_CLEARANCE_M = 0.35


@dataclass
class WorldFrame:
    frame: int
    t_s: float
    observations: list[FrameObservation]
    humans: list[HumanState]


class World:
    """One factory floor with ``num_robots`` robots and ``num_humans`` workers."""

    def __init__(self, scenario: int | ScenarioConfig = 3, num_robots: int = 4,
                 num_humans: int = 1, layout: Layout | str = "default",
                 detector: DetectorConfig | None = None) -> None:
        self.cfg = scenario if isinstance(scenario, ScenarioConfig) else scenario_config(scenario)
        self.layout = layout if isinstance(layout, Layout) else load_layout(layout)
        if not 1 <= num_robots <= len(self.layout.robots):
            raise ValueError(f"layout {self.layout.name!r} places 1..{len(self.layout.robots)} "
                             f"robots, asked for {num_robots}")
        if not 1 <= num_humans <= 8:
            raise ValueError(f"1..8 humans, asked for {num_humans}")
        self.num_robots = num_robots
        self.num_humans = num_humans
        self.detector_cfg = detector or DetectorConfig()
        self.obstacles = self.layout.obstacles if self.cfg.obstacles else ()
        furniture = [o.footprint() for o in self.layout.objects]
        walls = [o.footprint() for o in self.obstacles]
        self.walk_grid = OccupancyGrid(self.layout.floor_m, walls + furniture, WALK_CLEARANCE_M)
        self.fields = [self.walk_grid.distance_field(s.work_spot) for s in self.layout.stations]
        self.robot_grid = OccupancyGrid(self.layout.floor_m, walls + furniture,
                                        ROBOT_RADIUS_M + 0.15)
        self.static_occluders = Occluders.from_polygons(
            walls + furniture,
            [o.height_m for o in self.obstacles] +
            [o.z_m + o.size_m[2] for o in self.layout.objects],
            [-1] * len(walls) + list(range(len(self.layout.objects))))
        self.detector = GeometricDetector(self.layout.objects, self.detector_cfg, num_humans)
        self.robot_ids = [r.id for r in self.layout.robots[:num_robots]]
        self.frame = 0
        self._seeded = False

    def reset(self, seed: int | None = None) -> WorldFrame:
        ss = np.random.SeedSequence(seed)
        human_ss, robot_ss, det_ss = ss.spawn(3)
        h_rngs = [np.random.default_rng(s) for s in human_ss.spawn(self.num_humans)]
        self.humans = [Human(i + 1, self.layout, self.walk_grid, self.fields, self.cfg, r)
                       for i, r in enumerate(h_rngs)]
        for h in self.humans:
            h.others = [o for o in self.humans if o is not h]
        r_rngs = [np.random.default_rng(s) for s in robot_ss.spawn(self.num_robots)]
        self.robots = [Robot(p, self.layout, self.cfg.robots_move, self.robot_grid, r)
                       for p, r in zip(self.layout.robots[:self.num_robots], r_rngs,
                                       strict=True)]
        self.det_rngs = [np.random.default_rng(s) for s in det_ss.spawn(self.num_robots)]
        self.frame = 0
        self._seeded = True
        return self._observe()

    def step(self) -> WorldFrame:
        if not self._seeded:
            raise RuntimeError("call reset(seed=...) before step()")
        for h in self.humans:
            h.step()
        for r, obs in zip(self.robots, self._last_obs, strict=True):
            # A patrolling robot pans its camera towards the worker it just saw (its own
            # detection; the world only spares it the range estimate).
            seen = [h for h in self._last_states if h.id in obs.keypoints]
            r.track(min(seen, key=lambda h: np.hypot(*(h.xy - r.xy))).xy if seen else None)
            r.step()
        self.frame += 1
        return self._observe()

    def _observe(self) -> WorldFrame:
        states = [h.state() for h in self.humans]
        dynamic = Occluders.from_polygons(
            [r.footprint() for r in self.robots] + [_square(s.xy, HUMAN_RADIUS_M) for s in states],
            [ROBOT_HEIGHT_M] * len(self.robots) + [s.height_m for s in states],
            [2000 + i for i in range(len(self.robots))] + [1000 + s.id for s in states])
        t = self.frame * DT_S
        obs = []
        for i, r in enumerate(self.robots):
            # A robot's own body never blocks its own camera.
            occ = self.static_occluders.concat(_without_owner(dynamic, 2000 + i))
            obs.append(self.detector.detect(r.id, self.frame, t, r.pose, r.camera, states, occ,
                                            self.det_rngs[i]))
        self._last_obs, self._last_states = obs, states
        return WorldFrame(self.frame, t, obs, states)


def _square(xy: np.ndarray, r: float) -> np.ndarray:
    return np.asarray(xy) + np.array([[-r, -r], [r, -r], [r, r], [-r, r]])


def _without_owner(occ: Occluders, owner: int) -> Occluders:
    keep = occ.owners != owner
    return Occluders(occ.edges[keep], occ.tops_m[keep], occ.owners[keep])
