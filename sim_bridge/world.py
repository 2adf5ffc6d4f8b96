"""The simulated factory: a layout, workers, robots and their detectors, stepped at 10 Hz.

``World(...).reset(seed=...)`` starts an episode (Gymnasium habit); each ``step()`` returns one
``WorldFrame``: every robot's FrameObservation and the ground truth. One seed reaches every
random generator through ``np.random.SeedSequence``: workers, robots and each robot's detector
draw from their own streams, so adding a robot does not change what the workers do.

Three detectors: ``"geometric"`` (default, ``sim_bridge.detector``) works on the world itself;
``"pixels"`` renders every robot's camera image (``render``), damages it (``degrade``) and
detects from the image alone (``sim_bridge.pixels``, docs/camera.md); ``"onnx:MODEL.onnx"``
runs the user's YOLO export on the same images (``sim_bridge.yolo``, docs/detectors.md).
Rendering draws from its own seed streams, spawned after the others, so the geometric output of
a seed never changes.

Identity and pose (docs/world.md, "Identity and pose"): with ``ids="anonymous"`` (default) a
frame's person detections carry frame-local ids only (``sim_bridge.identity``); ``"oracle"``
keeps the true worker id. The reported ``pose`` carries a drifting localisation error
(``sim_bridge.pose_noise``, its own seed stream after the render streams); the detector still
projects from the true pose. ``WorldFrame.det_truth`` and ``true_poses`` keep the truth, for
scoring only.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sim_bridge.detector import DetectorConfig, GeometricDetector
from sim_bridge.humans import DT_S, Human, HumanState
from sim_bridge.identity import anonymize, true_ids
from sim_bridge.layout import Layout, load_layout
from sim_bridge.occlusion import Occluders
from sim_bridge.placement import place_robots
from sim_bridge.planner import OccupancyGrid
from sim_bridge.pose_noise import PoseNoise
from sim_bridge.robots import DEFAULT_CAMERA, ROBOT_HEIGHT_M, ROBOT_RADIUS_M, Robot
from sim_bridge.scenarios import ScenarioConfig, scenario_config
from swarm.detector_spec import DetectorSpec, parse_detector
from swarm.observation import FrameObservation

if TYPE_CHECKING:
    from sim_bridge.degrade import DegradeConfig
    from sim_bridge.pixels.detector import PixelDetector
    from sim_bridge.pixels.model import PixelModel
    from sim_bridge.render import RenderConfig
    from sim_bridge.yolo.detector import OnnxDetector

    ImageDetector = PixelDetector | OnnxDetector

log = logging.getLogger(__name__)

IDS = ("anonymous", "oracle")
# The one colour everybody wears in a same-clothes world (CLOTHING_COLORS index: blue).
SAME_CLOTHING = 2
# The world with the simulator's help (true ids, exact pose): for the detector studies, which
# score detections against the truth, and for ablations.
EXACT_WORLD = {"ids": "oracle", "pose_noise": (0.0, 0.0)}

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
    # What each robot's camera delivered this frame (BGR uint8, after degradation), in robot
    # order; None unless the world renders (pixel detector, or a RenderConfig given).
    images: list[np.ndarray] | None = None
    # Scoring only, never on a robot's path: per robot (robot order) the true worker id of
    # each detection row of its observation (int64 (M,), -1 for objects), and the exact
    # poses (R, 3) x_m, y_m, yaw_rad (the observations' `pose` carries the localisation error).
    det_truth: list[np.ndarray] = field(default_factory=list)
    true_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


class World:
    """One factory floor with ``num_robots`` robots and ``num_humans`` workers.

    ``detector`` is a ``DetectorConfig`` (geometric detector), or a ``--detector`` value:
    ``"geometric"``, ``"pixels"`` or ``"onnx:MODEL.onnx[,CLASSES.json]"``. ``render`` (a
    ``RenderConfig``) makes the world draw camera images even for the geometric detector (to
    save them); ``degrade`` damages them, every camera alike or per
    robot id (``{"r1": DegradeConfig(...)}``, the others clean); ``pixel_model`` is the fitted
    pixel detector (default: the shipped one).

    ``ids``: ``"anonymous"`` (person detections carry frame-local ids 0..K-1 in an order that
    carries no identity) or ``"oracle"`` (the true worker id). ``pose_noise``: stationary
    standard deviation of the reported pose's error (metres per axis, degrees of yaw).
    ``same_clothes``: every worker wears the same colour.
    """

    def __init__(self, scenario: int | ScenarioConfig = 3, num_robots: int = 4,
                 num_humans: int = 1, layout: Layout | str = "default",
                 detector: DetectorConfig | str | None = None,
                 render: RenderConfig | None = None,
                 degrade: DegradeConfig | Mapping[str, DegradeConfig] | None = None,
                 pixel_model: PixelModel | str | Path | None = None,
                 ids: str = "anonymous", pose_noise: tuple[float, float] = (0.10, 2.0),
                 same_clothes: bool = False) -> None:
        if ids not in IDS:
            raise ValueError(f"ids must be one of {IDS}, got {ids!r}")
        if len(pose_noise) != 2 or min(pose_noise) < 0 or not np.isfinite(pose_noise).all():
            raise ValueError(f"pose_noise must be (metres >= 0, degrees >= 0), got {pose_noise}")
        self.ids = ids
        self.pose_noise = (float(pose_noise[0]), float(pose_noise[1]))
        self.same_clothes = bool(same_clothes)
        self.cfg = scenario if isinstance(scenario, ScenarioConfig) else scenario_config(scenario)
        self.layout = layout if isinstance(layout, Layout) else load_layout(layout)
        # More robots than the layout places by hand: the rest by the coverage search.
        self.layout = place_robots(self.layout, num_robots, walk_clearance_m=WALK_CLEARANCE_M)
        if not 1 <= num_humans <= 8:
            raise ValueError(f"1..8 humans, asked for {num_humans}")
        self.num_robots = num_robots
        self.num_humans = num_humans
        self.detector_spec = DetectorSpec("geometric")
        if isinstance(detector, str):
            self.detector_spec = parse_detector(detector)
            self.detector_kind = self.detector_spec.kind
            self.detector_cfg = DetectorConfig()
        else:
            self.detector_kind = "geometric"
            self.detector_cfg = detector or DetectorConfig()
        if self.same_clothes and self.detector_kind == "pixels":
            # It finds one figure per clothing colour: alike-dressed workers merge into one.
            log.warning("same clothes with the pixel detector: it tells workers apart by "
                        "colour only, so workers close together in view merge")
        if degrade is not None and render is None and self.detector_kind == "geometric":
            raise ValueError("degrade needs rendered images: give render=RenderConfig() or "
                             "detector='pixels'")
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
        self.rig = None
        # The detector on the camera images (pixels or onnx), None for the geometric one.
        self.pixel_detector: ImageDetector | None = None
        if render is not None or self.detector_spec.needs_images:
            self._build_camera_path(render, degrade, pixel_model)
        self.robot_ids = [r.id for r in self.layout.robots[:num_robots]]
        if isinstance(degrade, Mapping):
            unknown = sorted(set(degrade) - set(self.robot_ids))
            if unknown:
                raise ValueError(f"degrade names robots {unknown} not in this world "
                                 f"({self.robot_ids})")
        self.frame = 0
        self._seeded = False

    def reset(self, seed: int | None = None) -> WorldFrame:
        ss = np.random.SeedSequence(seed)
        human_ss, robot_ss, det_ss = _streams(ss)
        self.humans = self._spawn_workers(human_ss)
        r_rngs = [np.random.default_rng(s) for s in robot_ss.spawn(self.num_robots)]
        self.robots = [Robot(p, self.layout, self.cfg.robots_move, self.robot_grid, r)
                       for p, r in zip(self.layout.robots[:self.num_robots], r_rngs,
                                       strict=True)]
        self.det_rngs = [np.random.default_rng(s) for s in det_ss.spawn(self.num_robots)]
        if self.rig is not None:
            self.rig.reset(ss.spawn(1)[0], self.num_robots)
        # Spawned by index after every other stream (render included, whether or not this world
        # renders): the workers, robots and detections of a seed never depend on pose noise.
        self.pose_err = PoseNoise(self.num_robots, *self.pose_noise, DT_S,
                                  np.random.default_rng(_child(ss, _POSE_STREAM)))
        self.frame = 0
        self._seeded = True
        return self._observe()

    def workers(self, seed: int) -> list[Human]:
        """The workers ``reset(seed)`` starts with, on their own: no robots, no cameras.

        Robots never change where a worker walks, so stepping these gives exactly the walks of
        the episode of that seed, at a fraction of the cost (``sim_bridge.true_state``).
        """
        return self._spawn_workers(_streams(np.random.SeedSequence(seed))[0])

    def _spawn_workers(self, human_ss: np.random.SeedSequence) -> list[Human]:
        rngs = [np.random.default_rng(s) for s in human_ss.spawn(self.num_humans)]
        clothing = SAME_CLOTHING if self.same_clothes else None
        humans = [Human(i + 1, self.layout, self.walk_grid, self.fields, self.cfg, r, clothing)
                  for i, r in enumerate(rngs)]
        for h in humans:
            h.others = [o for o in humans if o is not h]
        return humans

    def step(self) -> WorldFrame:
        if not self._seeded:
            raise RuntimeError("call reset(seed=...) before step()")
        for h in self.humans:
            h.step()
        for r, ids in zip(self.robots, self._last_truth, strict=True):
            # A patrolling robot pans its camera towards the worker it just saw (its own
            # detection; the world, the robot's motion controller here, spares it the range
            # estimate and so reads which worker each detection is).
            seen_ids = set(ids.tolist())
            seen = [h for h in self._last_states if h.id in seen_ids]
            r.track(min(seen, key=lambda h: np.hypot(*(h.xy - r.xy))).xy if seen else None)
            r.step()
        self.pose_err.step()
        self.frame += 1
        return self._observe()

    def _observe(self) -> WorldFrame:
        states = [h.state() for h in self.humans]
        t = self.frame * DT_S
        self._last_states = states
        # An ONNX model's person rows are anonymous: the instance masks say who they are.
        onnx = self.detector_kind == "onnx"
        cap = None if self.rig is None else self.rig.capture(self.robots, states, onnx)
        images = None if cap is None else cap.images
        if self.pixel_detector is not None and images is not None:
            obs = [self.pixel_detector.detect(r.id, self.frame, t, r.pose, self.rig.camera, img)
                   for r, img in zip(self.robots, images, strict=True)]
            if onnx:
                from sim_bridge.yolo.truth import label_persons

                obs = [label_persons(o, v) for o, v in zip(obs, cap.views, strict=True)]
        else:
            obs = self.geometric_observations()
        if images is not None:
            # The image travels with its observation in memory (appearance features read
            # their crops from it); it is never put on the wire or in an episode file.
            for o, img in zip(obs, images, strict=True):
                o.image = img
        obs, truth = self._identify(obs)
        true_poses = np.array([r.pose for r in self.robots], dtype=np.float64).reshape(-1, 3)
        for i, o in enumerate(obs):
            # The camera is where the robot is (the detector projected from the true pose);
            # only what the robot believes of its pose is off.
            o.pose = self.pose_err.apply(o.pose, i)
        self._last_truth = truth
        return WorldFrame(self.frame, t, obs, states, images, det_truth=truth,
                          true_poses=true_poses)

    def _identify(self, obs: list[FrameObservation]
                  ) -> tuple[list[FrameObservation], list[np.ndarray]]:
        """The observations as the ids mode has them, and the true worker id of every row."""
        if self.ids == "oracle":
            return obs, [true_ids(o) for o in obs]
        pairs = [anonymize(o) for o in obs]
        return [p[0] for p in pairs], [p[1] for p in pairs]

    def geometric_observations(self) -> list[FrameObservation]:
        """What the geometric detector reports of the current frame (with a pixel detector
        too: comparing both on the same frames is how the pixel detector is scored). Raw
        detector output, for scoring: true worker ids in ``tracks`` and the true pose."""
        states = self._last_states
        dynamic = Occluders.from_polygons(
            [r.footprint() for r in self.robots] + [_square(s.xy, HUMAN_RADIUS_M) for s in states],
            [ROBOT_HEIGHT_M] * len(self.robots) + [s.height_m for s in states],
            [2000 + i for i in range(len(self.robots))] + [1000 + s.id for s in states])
        t = self.frame * DT_S
        occ = self.static_occluders.concat(dynamic)
        # A robot's own body never blocks its own camera (the last field: its owner id).
        cameras = [(r.id, r.pose, r.camera, self.det_rngs[i], 2000 + i)
                   for i, r in enumerate(self.robots)]
        return self.detector.detect_frame(cameras, self.frame, t, states, occ)

    def _build_camera_path(self, render: RenderConfig | None,
                           degrade: DegradeConfig | Mapping[str, DegradeConfig] | None,
                           pixel_model: PixelModel | str | Path | None) -> None:
        # Imported here: the geometric world needs none of the image machinery.
        from sim_bridge.camera_rig import CameraRig
        from sim_bridge.degrade import DegradeConfig
        from sim_bridge.pixels.detector import PixelDetector
        from sim_bridge.pixels.model import load_model
        from sim_bridge.render import RenderConfig

        self.rig = CameraRig(self.layout, self.obstacles, render or RenderConfig(),
                             degrade or DegradeConfig(), DEFAULT_CAMERA)
        if self.detector_kind == "pixels":
            model = pixel_model if not isinstance(pixel_model, str | Path | None) \
                else load_model(pixel_model)
            self.pixel_detector = PixelDetector(model, self.num_humans)
        elif self.detector_kind == "onnx":
            from sim_bridge.yolo.detector import OnnxDetector

            self.pixel_detector = OnnxDetector.from_spec(self.detector_spec, self.num_humans)


def _streams(ss: np.random.SeedSequence) -> list[np.random.SeedSequence]:
    """The episode seed's independent streams: workers, robots, detectors (in that order).
    Child 3 is the render stream (``reset``), child 4 the pose noise."""
    return ss.spawn(3)


_POSE_STREAM = 4


def _child(ss: np.random.SeedSequence, index: int) -> np.random.SeedSequence:
    """The ``index``-th child of ``ss``, as ``ss.spawn`` would make it, whatever was spawned."""
    return np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, index),
                                  pool_size=ss.pool_size)


def _square(xy: np.ndarray, r: float) -> np.ndarray:
    return np.asarray(xy) + np.array([[-r, -r], [r, -r], [r, r], [-r, r]])
