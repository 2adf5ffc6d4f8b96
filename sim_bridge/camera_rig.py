"""The robots' cameras as image sources: render each robot's view, then damage it.

One rig per world. ``reset`` draws the episode's light and one noise stream per robot from the
episode's seed; ``capture`` returns what every camera delivers this frame (the degraded images)
together with the clean renders, so the images a detector saw can be saved or scored later.

The damage is one ``DegradeConfig`` for every camera, or a mapping from robot id to its own
(robots not in the mapping keep a clean camera): the paper's noise study reads as one robot's
camera failing while its neighbours still see (docs/camera.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sim_bridge.degrade import DegradeConfig, degrade
from sim_bridge.humans import HumanState
from sim_bridge.layout import Layout, Obstacle
from sim_bridge.render import Lighting, RenderConfig, RenderedView, Renderer
from sim_bridge.robots import Robot
from swarm.observation import CameraModel

_CLEAN = DegradeConfig()


@dataclass
class Capture:
    """One frame of every robot's camera: clean renders and the damaged images delivered."""

    views: list[RenderedView]
    images: list[np.ndarray]


class CameraRig:
    def __init__(self, layout: Layout, obstacles: Sequence[Obstacle], render: RenderConfig,
                 damage: DegradeConfig | Mapping[str, DegradeConfig], camera: CameraModel
                 ) -> None:
        self.renderer = Renderer(layout, obstacles, render, camera)
        self.render_cfg = render
        self.damage = damage
        self.light = Lighting()
        self.noise_rngs: list[np.random.Generator] = []

    @property
    def camera(self) -> CameraModel:
        """Camera model of the images the rig delivers."""
        return self.renderer.camera

    def reset(self, ss: np.random.SeedSequence, num_robots: int) -> None:
        light_ss, noise_ss = ss.spawn(2)
        if self.render_cfg.vary_lighting:
            self.light = Lighting.draw(np.random.default_rng(light_ss))
        self.noise_rngs = [np.random.default_rng(s) for s in noise_ss.spawn(num_robots)]

    def capture(self, robots: Sequence[Robot], humans: Sequence[HumanState],
                with_labels: bool = False) -> Capture:
        views = []
        for r in robots:
            others = [o.footprint() for o in robots if o is not r]
            views.append(self.renderer.render(r.pose, humans, others, self.light, with_labels))
        images = []
        for r, v, rng in zip(robots, views, self.noise_rngs, strict=True):
            cfg = self.damage_of(r.id)
            images.append(v.image if cfg.clean else degrade(v.image, cfg, rng))
        return Capture(views, images)

    def damage_of(self, robot: str) -> DegradeConfig:
        """The damage done to ``robot``'s camera."""
        if isinstance(self.damage, DegradeConfig):
            return self.damage
        return self.damage.get(robot, _CLEAN)
