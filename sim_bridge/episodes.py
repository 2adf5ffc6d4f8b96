"""Run the world for whole episodes and record them in the on-disk episode format."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from sim_bridge.detector import DetectorConfig
from sim_bridge.world import FPS, World, WorldFrame
from swarm.classes import NUM_KEYPOINTS
from swarm.data.episode import Episode

if TYPE_CHECKING:
    from sim_bridge.degrade import DegradeConfig

GENERATOR_VERSION = "sim_bridge-1"


@dataclass(frozen=True)
class EpisodeSpec:
    scenario: int = 3
    robots: int = 4
    humans: int = 1
    seconds: float = 60.0
    layout: str = "default"
    # Image-quality knob of the geometric detector (1 = clean).
    quality: float = 1.0
    # "geometric" (default) or "pixels": detection from rendered camera images (docs/camera.md)
    detector: str = "geometric"
    # Camera damage for the pixel detector: Gaussian blur kernel (odd px, 0 = none) and white
    # noise standard deviation in 8-bit intensity units.
    blur_kernel_px: int = 0
    noise_std_8bit: float = 0.0
    # Robots whose camera is damaged (empty: every robot); the others keep a clean camera.
    degrade_robots: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.seconds <= 0:
            raise ValueError("seconds must be positive")
        if self.detector not in ("geometric", "pixels"):
            raise ValueError(f"detector must be 'geometric' or 'pixels', got {self.detector!r}")
        if self.detector == "geometric" and (self.blur_kernel_px or self.noise_std_8bit):
            raise ValueError("blur and noise damage camera images: use detector='pixels' "
                             "(the geometric detector has the quality knob)")
        object.__setattr__(self, "degrade_robots", tuple(str(r) for r in self.degrade_robots))

    def world(self, render_images: bool = False) -> World:
        """The world of this spec; ``render_images`` makes a geometric world draw the camera
        images too (to save them), its detections unchanged."""
        if self.detector == "geometric":
            render = None
            if render_images:
                from sim_bridge.render import RenderConfig

                render = RenderConfig()
            return World(self.scenario, self.robots, self.humans, self.layout,
                         DetectorConfig(quality=self.quality), render=render)
        return World(self.scenario, self.robots, self.humans, self.layout, detector="pixels",
                     degrade=self.damage())

    def damage(self) -> DegradeConfig | dict[str, DegradeConfig]:
        """The camera damage as ``World`` takes it: one config, or one per damaged robot."""
        from sim_bridge.degrade import DegradeConfig

        cfg = DegradeConfig(blur_kernel_px=self.blur_kernel_px,
                            noise_std_8bit=self.noise_std_8bit)
        return {r: cfg for r in self.degrade_robots} if self.degrade_robots else cfg


def episode_seeds(seed: int, episodes: int) -> list[int]:
    """Independent per-episode seeds derived from one seed (same list whatever the workers)."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(episodes)]


def record_episode(world: World, seed: int, seconds: float) -> Episode:
    """Reset the world with ``seed`` and record ``seconds`` of frames."""
    frames = [world.reset(seed=seed)]
    for _ in range(round(seconds * FPS) - 1):
        frames.append(world.step())
    return frames_to_episode(world, frames, seed)


def frames_to_episode(world: World, frames: list[WorldFrame], seed: int) -> Episode:
    R, T, H = world.num_robots, len(frames), world.num_humans
    human_ids = [h.id for h in frames[0].humans]
    pose = np.zeros((R, T, 3), np.float32)
    vis = np.zeros((R, T), np.float32)
    kp = np.zeros((R, T, H, NUM_KEYPOINTS, 3), np.float32)
    kp_seen = np.zeros((R, T, H), bool)
    det_rf, det_cls, det_box, det_conf, det_track, det_color = [], [], [], [], [], []
    for r in range(R):
        for f, wf in enumerate(frames):
            o = wf.observations[r]
            pose[r, f] = o.pose
            vis[r, f] = o.visibility
            m = len(o.classes)
            det_rf.append(np.tile([r, f], (m, 1)))
            det_cls.append(o.classes)
            det_box.append(o.boxes_px)
            det_conf.append(o.confs)
            det_track.append(o.tracks)
            det_color.append(o.colors)
            for hi, hid in enumerate(human_ids):
                if hid in o.keypoints:
                    kp[r, f, hi] = o.keypoints[hid]
                    kp_seen[r, f, hi] = True
    truth_pos = np.array([[h.xy for h in wf.humans] for wf in frames], np.float32)
    truth_label = np.array([[h.label for h in wf.humans] for wf in frames], np.int8)
    truth_walk = np.array([[h.walking for h in wf.humans] for wf in frames], bool)
    layout = world.layout
    meta = {
        "generator": GENERATOR_VERSION, "scenario": world.cfg.scenario, "layout": layout.name,
        "seed": int(seed), "fps": FPS, "seconds": T / FPS,
        "robots": world.robot_ids, "humans": human_ids,
        "human_colors": [h.color_name for h in world.humans],
        "stations": layout.station_spots().round(3).tolist(),
        "floor_m": list(layout.floor_m), "quality": world.detector_cfg.quality,
        "robots_move": world.cfg.robots_move,
    }
    if world.detector_kind != "geometric" and world.rig is not None:
        dmg = world.rig.damage_of(world.robot_ids[0])
        meta.update(detector=world.detector_kind, blur=dmg.blur_kernel_px,
                    noise=dmg.noise_std_8bit, motion_blur=dmg.motion_blur_px,
                    jpeg_quality=dmg.jpeg_quality,
                    # Per robot (the first robot's figures above may not be everyone's).
                    damage={r: [world.rig.damage_of(r).blur_kernel_px,
                                world.rig.damage_of(r).noise_std_8bit]
                            for r in world.robot_ids})
    cat = np.concatenate
    return Episode(
        meta=meta, pose=pose,
        # The camera of the images the detections are in (the rendered size for pixels).
        camera=np.stack([o.camera.as_array() for o in frames[0].observations]
                        ).astype(np.float32),
        visibility=vis,
        det_rf=cat(det_rf).astype(np.int32).reshape(-1, 2),
        det_cls=cat(det_cls).astype(np.int16),
        det_box=cat(det_box).astype(np.float32).reshape(-1, 4),
        det_conf=cat(det_conf).astype(np.float32),
        det_track=cat(det_track).astype(np.int16),
        det_color=cat(det_color).astype(np.float32).reshape(-1, 3),
        kp=kp, kp_seen=kp_seen, truth_pos=truth_pos, truth_label=truth_label,
        truth_walking=truth_walk)
