"""The camera-noise study's episodes (swarm.studies.noise): one run of the world, the ego
robot's image damaged at every level.

The study (the models, the table) lives in swarm.studies.noise; this is the simulator's half,
handed to it as its ``LevelSource``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from sim_bridge.degrade import degrade
from sim_bridge.episodes import frames_to_episode
from sim_bridge.identity import true_ids
from sim_bridge.noise_study import level_damage
from sim_bridge.world import EXACT_WORLD, FPS, World, WorldFrame
from swarm.data.episode import Episode
from swarm.studies.noise import NoiseEvalConfig

_WORLDS: dict[tuple[int, int], World] = {}


def record_levels(cfg: NoiseEvalConfig, seed: int) -> list[Episode]:
    """One episode per level from ONE run of the world: every camera is rendered and detected
    once, clean; the ego robot's image is then damaged at each level (its own seeded noise
    stream per level) and detected again. The peers' detections are the same at every level
    by construction (static robots, their own clean cameras), and the work is ~3x less than
    one world per level."""
    key = (cfg.scenario, cfg.robots)
    world = _WORLDS.get(key)
    if world is None:
        world = _WORLDS[key] = World(cfg.scenario, cfg.robots, 1, detector="pixels",
                                             **EXACT_WORLD)
    if world.cfg.robots_move:
        raise ValueError("the noise study needs static robots (scenario 1 or 2): a moving "
                         "robot's path would depend on what its damaged camera saw")
    r = world.robot_ids.index(cfg.ego_robot)
    rngs = [np.random.default_rng(s)
            for s in np.random.SeedSequence([seed, 0xDA3A9E]).spawn(len(cfg.levels))]
    frames: list[list[WorldFrame]] = [[] for _ in cfg.levels]
    wf = world.reset(seed=seed)
    for k in range(round(cfg.seconds * FPS)):
        if k:
            wf = world.step()
        robot = world.robots[r]
        base = [dataclasses.replace(o, image=None) for o in wf.observations]
        for i, (level, rng) in enumerate(zip(cfg.levels, rngs, strict=True)):
            dmg = level_damage(level)
            obs = list(base)
            if not dmg.clean:
                img = degrade(wf.images[r], dmg, rng)
                obs[r] = world.pixel_detector.detect(robot.id, wf.frame, wf.t_s, robot.pose,
                                                     world.rig.camera, img)
            # The world has oracle ids: each row's track is its worker, re-detected rows too.
            frames[i].append(dataclasses.replace(wf, observations=obs, images=None,
                                                 det_truth=[true_ids(o) for o in obs]))
    episodes = []
    for level, fr in zip(cfg.levels, frames, strict=True):
        ep = frames_to_episode(world, fr, seed)
        ep.meta.update(blur=level.blur_kernel_px, noise=level.noise_std_8bit,
                       damage={rid: ([level.blur_kernel_px, level.noise_std_8bit]
                                     if rid == cfg.ego_robot else [0, 0.0])
                               for rid in world.robot_ids})
        episodes.append(ep)
    return episodes
