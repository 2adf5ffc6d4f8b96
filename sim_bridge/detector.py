"""What a YOLOv8-class detector (with pose head) would report from one robot's camera.

Geometric: the world is projected through the robot's pinhole camera; an object is found with a
probability that falls with distance, with the share of it hidden behind obstacles, furniture,
robots and people, with its size in the image and with the image-quality knob. Boxes and
keypoints jitter, confidences are noisy, rare false positives appear. Things outside the view
or fully hidden are never reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim_bridge import scalar
from sim_bridge.catalog import DETECTABILITY, OBJECT_COLORS
from sim_bridge.humans import HumanState
from sim_bridge.layout import PlacedObject
from sim_bridge.occlusion import Occluders, line_of_sight
from swarm.classes import NUM_KEYPOINTS, STATION_CLASSES, ObjectClass
from swarm.observation import CameraModel, FrameObservation


@dataclass(frozen=True)
class DetectorConfig:
    # Image quality in (0, 1]: 1 is a clean image; lower values stand for blur and noise
    # (the study of issue 6 maps kernel sizes and noise levels onto it).
    quality: float = 1.0
    # Range at which the detection probability of an unoccluded object has fallen to half.
    half_range_m: float = 11.0
    human_half_range_m: float = 14.0
    # Share of an object that must be visible before the detector can fire at all.
    min_visible: float = 0.2
    # Expected false positives per frame.
    false_positive_rate: float = 0.02
    # Box edge jitter as a share of box size, at quality 1.
    box_jitter: float = 0.03
    keypoint_jitter: float = 0.02

    def __post_init__(self) -> None:
        if not 0.0 < self.quality <= 1.0:
            raise ValueError(f"quality must be in (0, 1], got {self.quality}")


def _sample_points(obj: PlacedObject) -> np.ndarray:
    """(10, 3) points on an object: its corners pulled 10% inwards, centre, top centre."""
    c = obj.corners_3d()
    centre = c.mean(axis=0)
    shrunk = centre + 0.9 * (c - centre)
    top = centre.copy()
    top[2] = obj.z_m + obj.size_m[2]
    return np.vstack([shrunk, centre, top])


@dataclass
class _Rows:
    """The detections of one frame as they are drawn, one list per column."""

    cls: list[int] = field(default_factory=list)
    box: list[np.ndarray] = field(default_factory=list)
    conf: list[float] = field(default_factory=list)
    track: list[int] = field(default_factory=list)
    color: list[np.ndarray] = field(default_factory=list)
    kps: dict[int, np.ndarray] = field(default_factory=dict)

    def add(self, cls: int, box: np.ndarray, conf: float, track: int, color: np.ndarray) -> None:
        self.cls.append(cls)
        self.box.append(box)
        self.conf.append(conf)
        self.track.append(track)
        self.color.append(color)


class GeometricDetector:
    """Detections of the static objects and the humans seen by one camera."""

    def __init__(self, objects: tuple[PlacedObject, ...], config: DetectorConfig,
                 num_humans_in_scene: int) -> None:
        self.objects = objects
        self.cfg = config
        self.obj_points = np.stack([_sample_points(o) for o in objects])         # (O, S, 3)
        self.obj_corners = np.stack([o.corners_3d() for o in objects])           # (O, 8, 3)
        self.obj_cls = np.array([int(o.cls) for o in objects], dtype=np.int64)
        self.obj_base_p = np.array([DETECTABILITY[o.cls] for o in objects])
        self.obj_colors = np.array([OBJECT_COLORS[o.cls] for o in objects], dtype=np.float64)
        self.num_objects = len(objects)
        # The owner id of each of obj_points' points, flattened.
        self.obj_owners = np.repeat(np.arange(len(objects)), self.obj_points.shape[1])
        self.num_humans = num_humans_in_scene

    def scene_points(self, humans: list[HumanState]) -> np.ndarray:
        """(O * S + 21 * H, 3): the objects' sample points, then every worker's body points
        (``_human_points``). The same for every camera of a frame: the world makes it once
        per frame and hands it to each ``detect``."""
        return np.vstack([self.obj_points.reshape(-1, 3), *(_human_points(h) for h in humans)])

    # owner ids: objects 0..O-1, then humans 1000 + id, robots 2000 + index, obstacles -1.
    def detect(self, robot: str, frame: int, t_s: float, pose: np.ndarray, cam: CameraModel,
               humans: list[HumanState], occ: Occluders,
               rng: np.random.Generator, points: np.ndarray | None = None,
               exclude_owner: int | None = None) -> FrameObservation:
        """One frame's detections: the objects, then the humans, then perhaps a false
        positive, in that order (the order of the draws from ``rng``).

        ``points``: ``scene_points(humans)`` if the caller has it; ``exclude_owner``: the
        occluders of that owner (the camera's own robot) block nothing."""
        eye = np.array([pose[0], pose[1], cam.mount_height_m])
        rows = _Rows()
        if points is None:
            points = self.scene_points(humans)
        # Projection and line of sight of every point at once (no draws from rng there).
        uv, depth = project(points, pose, cam)
        in_view = _in_view(uv, depth, cam)
        los = np.zeros(len(points), dtype=bool)
        if in_view.any():
            owners = np.concatenate([self.obj_owners,
                                     np.repeat(np.array([1000 + h.id for h in humans], np.int64),
                                               _BODY_POINTS)])
            los[in_view] = line_of_sight(eye, points[in_view], owners[in_view], occ,
                                         exclude_owner)
        n = self.obj_points.shape[0] * self.obj_points.shape[1]
        self._detect_objects(rows, pose, cam, uv[:n], depth[:n], in_view[:n] & los[:n], rng)
        seen_humans = self._detect_humans(rows, pose, cam, humans, uv[n:], depth[n:],
                                          in_view[n:], los[n:], rng)
        self._false_positive(rows, cam, rng)
        visibility = visibility_ratio(rows.cls, seen_humans, self.num_humans)
        m = len(rows.cls)
        return FrameObservation(
            robot=robot, frame=frame, t_s=t_s, pose=pose.astype(np.float64), camera=cam,
            classes=np.asarray(rows.cls, dtype=np.int64).reshape(m),
            boxes_px=np.asarray(rows.box, dtype=np.float32).reshape(m, 4),
            confs=np.asarray(rows.conf, dtype=np.float32).reshape(m),
            tracks=np.asarray(rows.track, dtype=np.int64).reshape(m),
            colors=np.asarray(rows.color, dtype=np.float32).reshape(m, 3),
            keypoints=rows.kps, visibility=float(visibility))

    def _detect_objects(self, rows: _Rows, pose: np.ndarray, cam: CameraModel,
                        uv: np.ndarray, depth: np.ndarray, seen: np.ndarray,
                        rng: np.random.Generator) -> None:
        """The static objects seen enough (visible share, range, box size) and drawn, from
        their sample points' projection and whether each is in view and in sight."""
        n_obj, n_pts, _ = self.obj_points.shape
        vis_frac = seen.reshape(n_obj, n_pts).mean(axis=1)
        centre_depth = depth.reshape(n_obj, n_pts)[:, n_pts - 2]
        cand = np.flatnonzero(vis_frac >= self.cfg.min_visible)
        boxes, ok = _boxes_from_corners(self.obj_corners[cand], pose, cam)
        p_all = self.obj_base_p[cand] * self._p_seen(vis_frac[cand], centre_depth[cand],
                                                          boxes, self.cfg.half_range_m)
        for i, box, p in zip(cand[ok], boxes[ok], p_all[ok], strict=True):
            if rng.random() >= p:
                continue
            conf = scalar.clip(0.35 + 0.6 * p * self.cfg.quality + rng.normal(0.0, 0.05),
                               0.05, 0.99)
            rows.add(self.obj_cls[i], self._jitter(box, cam, rng), conf, -1,
                     np.clip(self.obj_colors[i] + rng.normal(0, 0.04, 3), 0, 1))

    def _detect_humans(self, rows: _Rows, pose: np.ndarray, cam: CameraModel,
                       humans: list[HumanState], uv: np.ndarray, depth: np.ndarray,
                       in_view: np.ndarray, los: np.ndarray, rng: np.random.Generator) -> int:
        """The workers seen and drawn, with their keypoints; returns how many. ``uv`` ..
        ``los``: their body points' (``_BODY_POINTS`` each, worker after worker) projection,
        in view and in sight."""
        seen_humans = 0
        for k, h in enumerate(humans):
            part = slice(k * _BODY_POINTS, (k + 1) * _BODY_POINTS)
            uvb, db, inv, losb = uv[part], depth[part], in_view[part], los[part]
            vf = float((inv & losb).mean())
            if vf < self.cfg.min_visible:
                continue
            box = _box_from_uv(uvb[db > 0.3], cam)
            if box is None:
                continue
            dist = float(np.hypot(h.xy[0] - pose[0], h.xy[1] - pose[1]))
            # People are the class a detector is best at, even half hidden.
            p = 0.99 * float(self._p_seen(np.array([vf]), np.array([dist]), box[None],
                                          self.cfg.human_half_range_m, 0.35)[0])
            if rng.random() >= p:
                continue
            seen_humans += 1
            conf = scalar.clip(0.4 + 0.58 * p * self.cfg.quality + rng.normal(0.0, 0.04),
                               0.05, 0.99)
            jbox = self._jitter(box, cam, rng)
            rows.add(int(ObjectClass.HUMAN), jbox, conf, h.id,
                     np.clip(np.asarray(h.color) + rng.normal(0, 0.05, 3), 0, 1))
            rows.kps[h.id] = self._keypoints(h, pose, cam, uvb[:NUM_KEYPOINTS],
                                             (inv & losb)[:NUM_KEYPOINTS], jbox, rng)
        return seen_humans

    def _false_positive(self, rows: _Rows, cam: CameraModel, rng: np.random.Generator) -> None:
        """Now and then a box of a random class where nothing is (more at lower quality)."""
        if rng.random() < self.cfg.false_positive_rate / self.cfg.quality:
            w = rng.uniform(20, 120)
            hgt = rng.uniform(20, 120)
            x1 = rng.uniform(0, cam.width_px - w)
            y1 = rng.uniform(cam.cy_px - 40, cam.height_px - hgt)
            cls = int(rng.integers(1, len(ObjectClass)))
            box = np.array([x1, y1, x1 + w, y1 + hgt])
            rows.add(cls, box, float(rng.uniform(0.26, 0.5)), -1, rng.uniform(0, 1, 3))

    def _p_seen(self, vis_frac: np.ndarray, dist_m: np.ndarray, boxes: np.ndarray,
                     half_range_m: float, full_visible: float = 0.55) -> np.ndarray:
        """Detection probability of K things: (K,) visible shares, ranges, (K, 4) boxes."""
        q = self.cfg.quality
        p_vis = np.clip((vis_frac - self.cfg.min_visible) /
                        (full_visible - self.cfg.min_visible), 0.0, 1.0)
        p_dist = 1.0 / (1.0 + np.exp((dist_m - half_range_m) / 1.5))
        size = np.minimum(boxes[:, 3] - boxes[:, 1], boxes[:, 2] - boxes[:, 0])
        p_size = np.clip((size - 4.0) / 10.0, 0.0, 1.0)
        return p_vis * p_dist * p_size * q ** 1.5

    def _jitter(self, box: np.ndarray, cam: CameraModel, rng: np.random.Generator) -> np.ndarray:
        w, h = box[2] - box[0], box[3] - box[1]
        s = self.cfg.box_jitter / self.cfg.quality
        j = (box + rng.normal(0.0, 1.0, 4) * np.array([w, h, w, h]) * s).tolist()
        x1, x2 = sorted(scalar.clip(v, 0, cam.width_px - 1) for v in (j[0], j[2]))
        y1, y2 = sorted(scalar.clip(v, 0, cam.height_px - 1) for v in (j[1], j[3]))
        return np.array([x1, y1, max(x2, x1 + 1.0), max(y2, y1 + 1.0)])

    def _keypoints(self, h: HumanState, pose: np.ndarray, cam: CameraModel, uv: np.ndarray,
                   visible: np.ndarray, box: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        q = self.cfg.quality
        bh = float(box[3] - box[1])
        xy = uv + rng.normal(0.0, self.cfg.keypoint_jitter * bh / q, uv.shape)
        # Self-occlusion: the face is hidden from behind, the far side of the body from the side.
        to_cam = np.array([pose[0] - h.xy[0], pose[1] - h.xy[1]])
        to_cam /= max(1e-9, float(np.linalg.norm(to_cam)))
        facing = float(np.cos(h.head_yaw) * to_cam[0] + np.sin(h.head_yaw) * to_cam[1])
        left = np.array([-np.sin(h.body_yaw), np.cos(h.body_yaw)])
        side = float(left @ to_cam)
        conf = np.where(visible, 0.88, 0.18) + rng.normal(0.0, 0.05, NUM_KEYPOINTS)
        conf[0:3] -= scalar.clip(-facing, 0.0, 1.0) * 0.6
        conf[_LEFT_KP] -= scalar.clip(-side, 0.0, 1.0) * 0.35
        conf[_RIGHT_KP] -= scalar.clip(side, 0.0, 1.0) * 0.35
        conf = np.clip(conf * (0.6 + 0.4 * q), 0.01, 0.99)
        xy[:, 0] = np.clip(xy[:, 0], 0, cam.width_px - 1)
        xy[:, 1] = np.clip(xy[:, 1], 0, cam.height_px - 1)
        return np.column_stack((xy, conf)).astype(np.float32)


def visibility_ratio(classes: list[int] | np.ndarray, humans_seen: int, humans_in_scene: int
                     ) -> float:
    """Share of the scene's parts that a robot sees: each station counts as seen when one of its
    objects is detected (a chair counts for both stations that have chairs), each human when
    detected. In [0, 1]; computable by any detector from class ids alone (docs/world.md)."""
    present = {int(c) for c in classes}
    stations = sum(1 for objs in STATION_CLASSES.values() if present & {int(o) for o in objs})
    return (stations + humans_seen) / (len(STATION_CLASSES) + humans_in_scene)


def project(points: np.ndarray, pose: np.ndarray, cam: CameraModel
            ) -> tuple[np.ndarray, np.ndarray]:
    """Pinhole projection of world points (P, 3): pixels (P, 2) and depth along the axis (P,)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    dx = points[:, 0] - pose[0]
    dy = points[:, 1] - pose[1]
    depth = dx * c + dy * s
    right = dx * s - dy * c
    up = points[:, 2] - cam.mount_height_m
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(depth > 1e-6, depth, np.nan)
        u = cam.cx_px + cam.fx_px * right / safe
        v = cam.cy_px - cam.fy_px * up / safe
    return np.stack([u, v], axis=-1), depth


def _in_view(uv: np.ndarray, depth: np.ndarray, cam: CameraModel) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return ((depth > 0.3) & (depth < cam.range_m) & (uv[:, 0] >= 0) &
                (uv[:, 0] < cam.width_px) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height_px))


def _box_from_uv(uv: np.ndarray, cam: CameraModel) -> np.ndarray | None:
    if len(uv) == 0:
        return None
    x1, y1 = np.nanmin(uv, axis=0).tolist()
    x2, y2 = np.nanmax(uv, axis=0).tolist()
    x1, x2 = scalar.clip(x1, 0, cam.width_px - 1), scalar.clip(x2, 0, cam.width_px - 1)
    y1, y2 = scalar.clip(y1, 0, cam.height_px - 1), scalar.clip(y2, 0, cam.height_px - 1)
    if x2 - x1 < 2 or y2 - y1 < 2:
        return None
    return np.array([x1, y1, x2, y2], dtype=np.float64)


def _boxes_from_corners(corners: np.ndarray, pose: np.ndarray, cam: CameraModel
                        ) -> tuple[np.ndarray, np.ndarray]:
    """``_box_from_uv`` of many objects at once: (K, C, 3) corners -> (K, 4) boxes and (K,)
    whether each has one (corners in front of the camera spanning at least 2 px)."""
    k, c, _ = corners.shape
    uv, d = project(corners.reshape(-1, 3), pose, cam)
    uv, front = uv.reshape(k, c, 2), (d > 0.3).reshape(k, c)
    lo = np.where(front[..., None], uv, np.inf).min(axis=1)
    hi = np.where(front[..., None], uv, -np.inf).max(axis=1)
    limit = np.array([cam.width_px - 1, cam.height_px - 1], dtype=np.float64)
    lo, hi = np.clip(lo, 0, limit), np.clip(hi, 0, limit)
    ok = front.any(axis=1) & (hi[:, 0] - lo[:, 0] >= 2) & (hi[:, 1] - lo[:, 1] >= 2)
    return np.concatenate([lo, hi], axis=1), ok


_BODY_POINTS = NUM_KEYPOINTS + 4
# COCO keypoints of the left and of the right side of the body.
_LEFT_KP = np.array([1, 3, 5, 7, 9, 11, 13, 15])
_RIGHT_KP = np.array([2, 4, 6, 8, 10, 12, 14, 16])


def _human_points(h: HumanState) -> np.ndarray:
    """(21, 3): the 17 keypoints, then the top of the head, the torso centre and both feet."""
    kp = h.keypoints
    top = kp[0:5].mean(axis=0)
    top[2] = kp[0:5, 2].max() + 0.1 * h.height_m
    torso = kp[[5, 6, 11, 12]].mean(axis=0)
    feet = kp[15:17].copy()
    feet[:, 2] = 0.0
    return np.vstack([kp, top, torso, feet])
