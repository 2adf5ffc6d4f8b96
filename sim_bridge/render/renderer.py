"""Each robot's camera view of the simulated hall, drawn with OpenCV.

Back to front: the roof colour, the four walls, the floor with its tile joints, then every
object, rack, robot and worker in painter's order (``ordering.paint_order``), each box with its
camera-facing faces shaded by the episode's light and each worker as an articulated figure.
The same calls can fill a semantic label map and an instance map, the renderer's own ground
truth for fitting and scoring the pixel detector.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim_bridge.humans import HumanState
from sim_bridge.layout import Layout, Obstacle, PlacedObject
from sim_bridge.render import palette
from sim_bridge.render.camera_space import CameraView
from sim_bridge.render.canvas import Canvas
from sim_bridge.render.config import RenderConfig, render_camera
from sim_bridge.render.figure import draw_figure
from sim_bridge.render.lighting import Lighting
from sim_bridge.render.ordering import Footprint, paint_order
from sim_bridge.render.solids import BoxSet, box_corners, draw_box
from sim_bridge.robots import ROBOT_HEIGHT_M
from swarm.observation import CameraModel

# Footprint half-side of a worker for the painter's order (the world's occluder square).
PERSON_HALF_M = 0.25
_MAST_HALF_M = 0.06
_MAST_TOP_M = 1.5


@dataclass
class RenderedView:
    """One rendered camera image (BGR uint8) with the camera model of that image.

    ``labels`` (semantic, ``render.palette``) and ``instances`` (0 background, else 1 + index
    into ``instance_keys``) are present only when asked for; ``instance_keys`` names each
    instance as ("object", layout object index), ("obstacle", i), ("robot", i) or
    ("human", human id).
    """

    image: np.ndarray
    camera: CameraModel
    labels: np.ndarray | None = None
    instances: np.ndarray | None = None
    instance_keys: list[tuple[str, int]] | None = None


class Renderer:
    """Draws the views of one layout; build once per world, call ``render`` per robot-frame."""

    def __init__(self, layout: Layout, obstacles: Sequence[Obstacle], cfg: RenderConfig,
                 camera: CameraModel) -> None:
        self.layout = layout
        self.cfg = cfg
        self.camera = render_camera(camera, cfg)
        self.objects: tuple[PlacedObject, ...] = layout.objects
        self.obstacles = tuple(obstacles)
        self._static = [Footprint(o.footprint(), o.z_m) for o in self.objects] + \
            [Footprint(o.footprint(), 0.0) for o in self.obstacles]
        self._boxes = BoxSet(
            np.stack([o.corners_3d() for o in self.objects] +
                     [box_corners(o.footprint(), 0.0, o.height_m) for o in self.obstacles]),
            np.array([palette.OBJECT_RGB[int(o.cls)] for o in self.objects] +
                     [palette.OBSTACLE_RGB.get(o.kind, palette.DEFAULT_OBSTACLE_RGB)
                      for o in self.obstacles]).reshape(-1, 3),
            [palette.object_label(int(o.cls)) for o in self.objects] +
            [palette.OBSTACLE] * len(self.obstacles))
        W, D = layout.floor_m
        self._floor = np.array([[0.0, 0.0, 0.0], [W, 0.0, 0.0], [W, D, 0.0], [0.0, D, 0.0]])
        t = cfg.tile_m
        xs = np.arange(t, W - 1e-6, t)
        ys = np.arange(t, D - 1e-6, t)
        self._joints = np.array([[[x, 0.0, 0.0], [x, D, 0.0]] for x in xs] +
                                [[[0.0, y, 0.0], [W, y, 0.0]] for y in ys]).reshape(-1, 2, 3)
        self._half_fov = 0.5 * self.camera.hfov_rad

    def render(self, pose: np.ndarray, humans: Sequence[HumanState],
               robot_footprints: Sequence[np.ndarray], light: Lighting,
               with_labels: bool = False) -> RenderedView:
        """The view from ``pose`` (x_m, y_m, yaw_rad); ``robot_footprints`` are the *other*
        robots (a camera never sees its own body)."""
        view = CameraView(pose, self.camera, self.cfg.near_m)
        canvas = Canvas(view, light.bgr(palette.CEILING_RGB, light.exposure), with_labels,
                        self.cfg.antialias, palette.CEILING)
        self._draw_hall(canvas, light)
        items = list(self._static)
        items += [Footprint(np.asarray(fp), 0.0) for fp in robot_footprints]
        items += [Footprint(_square(h.xy, PERSON_HALF_M), 0.0, person=True) for h in humans]
        n_obj, n_obs, n_rob = len(self.objects), len(self.obstacles), len(robot_footprints)
        keys: list[tuple[str, int]] = []
        self._boxes.prepare(canvas, light)
        for idx in paint_order(items, view, self._half_fov):
            keys.append(_key(idx, n_obj, n_obs, n_rob, humans))
            canvas.instance = min(255, len(keys))
            if idx < n_obj + n_obs:
                self._boxes.draw(canvas, idx)
            elif idx < n_obj + n_obs + n_rob:
                self._draw_robot(canvas, np.asarray(robot_footprints[idx - n_obj - n_obs]),
                                 light)
            else:
                draw_figure(canvas, humans[idx - n_obj - n_obs - n_rob], light)
        return RenderedView(canvas.image, self.camera, canvas.labels, canvas.instances,
                            keys if with_labels else None)

    def _draw_hall(self, canvas: Canvas, light: Lighting) -> None:
        view = canvas.view
        W, D = self.layout.floor_m
        top = self.cfg.wall_height_m
        corners = [(0.0, 0.0), (W, 0.0), (W, D), (0.0, D)]
        centre = np.array([W / 2, D / 2])
        for k in range(4):
            (x0, y0), (x1, y1) = corners[k], corners[(k + 1) % 4]
            quad = np.array([[x0, y0, 0.0], [x1, y1, 0.0], [x1, y1, top], [x0, y0, top]])
            inward = centre - 0.5 * np.array([x0 + x1, y0 + y1])
            n = np.array([*(inward / np.linalg.norm(inward)), 0.0])
            shade = float(light.shade(n[None])[0])
            canvas.polygon(view.to_cam(quad), light.bgr(palette.WALL_RGB, shade), palette.WALL)
        floor_shade = float(light.shade(np.array([[0.0, 0.0, 1.0]]))[0])
        canvas.polygon(view.to_cam(self._floor), light.bgr(palette.FLOOR_RGB, floor_shade),
                       palette.FLOOR)
        canvas.segments(view.to_cam(self._joints.reshape(-1, 3)).reshape(-1, 2, 3),
                        light.bgr(palette.TILE_RGB, floor_shade), palette.FLOOR)

    def _draw_robot(self, canvas: Canvas, footprint: np.ndarray, light: Lighting) -> None:
        draw_box(canvas, box_corners(footprint, 0.0, ROBOT_HEIGHT_M), palette.ROBOT_RGB, light,
                 palette.ROBOT)
        c = footprint.mean(axis=0)
        draw_box(canvas, box_corners(_square(c, _MAST_HALF_M), ROBOT_HEIGHT_M, _MAST_TOP_M),
                 palette.ROBOT_TOP_RGB, light, palette.ROBOT)


def _square(xy: np.ndarray, half: float) -> np.ndarray:
    return np.asarray(xy, dtype=np.float64) + np.array([[-half, -half], [half, -half],
                                                         [half, half], [-half, half]])


def _key(idx: int, n_obj: int, n_obs: int, n_rob: int, humans: Sequence[HumanState]
         ) -> tuple[str, int]:
    if idx < n_obj:
        return ("object", idx)
    if idx < n_obj + n_obs:
        return ("obstacle", idx - n_obj)
    if idx < n_obj + n_obs + n_rob:
        return ("robot", idx - n_obj - n_obs)
    return ("human", humans[idx - n_obj - n_obs - n_rob].id)
