"""Run the world for whole episodes and record them in the on-disk episode format."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from sim_bridge.detector import DetectorConfig
from sim_bridge.world import FPS, World, WorldFrame
from swarm.classes import NUM_KEYPOINTS
from swarm.data.episode import Episode
from swarm.detector_spec import detector_kind

if TYPE_CHECKING:
    from sim_bridge.degrade import DegradeConfig

# 2: the reported robot pose carries the drifting localisation error by default (0.10 m, 2 deg).
GENERATOR_VERSION = "sim_bridge-2"


@dataclass(frozen=True)
class EpisodeSpec:
    scenario: int = 3
    robots: int = 4
    humans: int = 1
    seconds: float = 60.0
    layout: str = "default"
    # Image-quality knob of the geometric detector (1 = clean).
    quality: float = 1.0
    # "geometric" (default), "pixels" (detection from rendered camera images, docs/camera.md)
    # or "onnx:MODEL.onnx[,CLASSES.json]" (the user's YOLO export on them, docs/detectors.md).
    detector: str = "geometric"
    # Camera damage for the image detectors: Gaussian blur kernel (odd px, 0 = none) and white
    # noise standard deviation in 8-bit intensity units.
    blur_kernel_px: int = 0
    noise_std_8bit: float = 0.0
    # Robots whose camera is damaged (empty: every robot); the others keep a clean camera.
    degrade_robots: tuple[str, ...] = ()
    # Identity and localisation (docs/world.md): "anonymous" frame-local person ids or the
    # "oracle" worker id; stationary std of the reported pose's drifting error; one colour
    # for every worker. Recorded episodes are always keyed by the true worker (``training``).
    ids: str = "anonymous"
    pose_noise_m: float = 0.10
    pose_noise_deg: float = 2.0
    same_clothes: bool = False

    def __post_init__(self) -> None:
        if self.seconds <= 0:
            raise ValueError("seconds must be positive")
        if self.ids not in ("anonymous", "oracle"):
            raise ValueError(f"ids must be 'anonymous' or 'oracle', got {self.ids!r}")
        if not (self.pose_noise_m >= 0 and self.pose_noise_deg >= 0):
            raise ValueError(f"pose noise must be >= 0, got {self.pose_noise_m} m, "
                             f"{self.pose_noise_deg} deg")
        kind = detector_kind(self.detector)
        if kind == "geometric" and (self.blur_kernel_px or self.noise_std_8bit):
            raise ValueError("blur and noise damage camera images: use detector='pixels' "
                             "(the geometric detector has the quality knob)")
        object.__setattr__(self, "degrade_robots", tuple(str(r) for r in self.degrade_robots))
        object.__setattr__(self, "same_clothes", bool(self.same_clothes))

    @property
    def pose_noise(self) -> tuple[float, float]:
        return (float(self.pose_noise_m), float(self.pose_noise_deg))

    def training(self) -> EpisodeSpec:
        """This spec as data sets record it: oracle ids (episodes are labelled by true worker)
        and the same pose noise (what a robot will believe of its pose)."""
        return replace(self, ids="oracle")

    def world(self, render_images: bool = False) -> World:
        """The world of this spec; ``render_images`` makes a geometric world draw the camera
        images too (to save them), its detections unchanged."""
        if self.detector == "geometric":
            render = None
            if render_images:
                from sim_bridge.render import RenderConfig

                render = RenderConfig()
            return World(self.scenario, self.robots, self.humans, self.layout,
                         DetectorConfig(quality=self.quality), render=render, **self._who())
        return World(self.scenario, self.robots, self.humans, self.layout,
                     detector=self.detector, degrade=self.damage(), **self._who())

    def _who(self) -> dict:
        return {"ids": self.ids, "pose_noise": self.pose_noise, "same_clothes": self.same_clothes}

    def damage(self) -> DegradeConfig | dict[str, DegradeConfig]:
        """The camera damage as ``World`` takes it: one config, or one per damaged robot."""
        from sim_bridge.degrade import DegradeConfig

        cfg = DegradeConfig(blur_kernel_px=self.blur_kernel_px,
                            noise_std_8bit=self.noise_std_8bit)
        return {r: cfg for r in self.degrade_robots} if self.degrade_robots else cfg


def record_episode(world: World, seed: int, seconds: float) -> Episode:
    """Reset the world with ``seed`` and record ``seconds`` of frames."""
    frames = [world.reset(seed=seed)]
    for _ in range(round(seconds * FPS) - 1):
        frames.append(world.step())
    return frames_to_episode(world, frames, seed)


def frames_to_episode(world: World, frames: list[WorldFrame], seed: int) -> Episode:
    R, T, H = world.num_robots, len(frames), world.num_humans
    human_ids = [h.id for h in frames[0].humans]
    # Episodes are keyed by the true worker whatever the world's ids mode: a detection's
    # track is its true id (det_truth), its keypoints go to that worker.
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
            truth = wf.det_truth[r] if wf.det_truth else o.tracks
            if len(truth) != m:
                raise ValueError(f"frame {wf.frame}, robot {o.robot}: det_truth has {len(truth)} "
                                 f"rows for {m} detections (an observation replaced without "
                                 "its truth?)")
            det_track.append(truth)
            det_color.append(o.colors)
            kps = _keypoints_by_truth(o, truth)
            for hi, hid in enumerate(human_ids):
                if hid in kps:
                    kp[r, f, hi] = kps[hid]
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
        "pose_noise": list(world.pose_noise), "same_clothes": world.same_clothes,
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
        if world.detector_kind == "onnx":
            # Which export made the detections (its file name; the data set does not hold it).
            meta.update(detector_spec=str(world.detector_spec))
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


def _keypoints_by_truth(obs, truth: np.ndarray) -> dict[int, np.ndarray]:
    """The observation's keypoints keyed by true worker id (``truth``: per detection row)."""
    if np.array_equal(obs.tracks, truth):
        return obs.keypoints
    out = {}
    for row in np.flatnonzero((obs.classes == 0) & (truth >= 0)):
        kp = obs.keypoints.get(int(obs.tracks[row]))
        if kp is not None:
            out[int(truth[row])] = kp
    return out
