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

# One camera of a frame for GeometricDetector.detect_frame: robot id, true pose (3,), camera
# model, the camera's detection rng, the owner id of the occluders that block nothing for it.
Camera = tuple[str, np.ndarray, CameraModel, np.random.Generator, int | None]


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
        (``_human_points``): the same for every camera of a frame, made once per frame."""
        return np.vstack([self.obj_points.reshape(-1, 3), *(_human_points(h) for h in humans)])

    # owner ids: objects 0..O-1, then humans 1000 + id, robots 2000 + index, obstacles -1.
    def detect(self, robot: str, frame: int, t_s: float, pose: np.ndarray, cam: CameraModel,
               humans: list[HumanState], occ: Occluders,
               rng: np.random.Generator, exclude_owner: int | None = None) -> FrameObservation:
        """One camera's detections of one frame (``detect_frame`` of that camera alone)."""
        return self.detect_frame([(robot, pose, cam, rng, exclude_owner)], frame, t_s, humans,
                                 occ)[0]

    def detect_frame(self, cameras: list[Camera], frame: int, t_s: float,
                     humans: list[HumanState], occ: Occluders) -> list[FrameObservation]:
        """Every camera's detections of one frame, camera by camera: the objects, then the
        humans, then perhaps a false positive, in that order (the order of the draws from
        the camera's ``rng``). ``cameras``: (robot, pose, camera model, rng, owner id of the
        occluders that block nothing for it: its own robot's, or None).

        The geometry (projection, boxes, detection probabilities) is worked out for all the
        cameras that share a camera model at once: the same arithmetic on each element as
        camera by camera, with one NumPy call per step instead of one per camera."""
        models = {c[2] for c in cameras}
        if len(models) > 1:
            return [self.detect_frame([c], frame, t_s, humans, occ)[0] for c in cameras]
        cam = cameras[0][2]
        poses = np.array([c[1] for c in cameras], dtype=np.float64).reshape(-1, 3)
        points = self.scene_points(humans)
        owners = np.concatenate([self.obj_owners,
                                 np.repeat(np.array([1000 + h.id for h in humans], np.int64),
                                           _BODY_POINTS)])
        uv, depth = project(points, poses, cam)                        # (R, N, 2), (R, N)
        in_view = _in_view(uv, depth, cam)
        los = np.zeros(in_view.shape, dtype=bool)
        for r, (_, pose, _, _, exclude) in enumerate(cameras):
            if in_view[r].any():
                eye = np.array([pose[0], pose[1], cam.mount_height_m])
                los[r, in_view[r]] = line_of_sight(eye, points[in_view[r]], owners[in_view[r]],
                                                   occ, exclude)
        seen = in_view & los
        n = self.obj_points.shape[0] * self.obj_points.shape[1]
        objects = self._object_odds(poses, cam, depth[:, :n], seen[:, :n])
        people = self._human_odds(poses, cam, humans, uv[:, n:], depth[:, n:], seen[:, n:])
        out = []
        for r, (robot, pose, _, rng, _) in enumerate(cameras):
            rows = _Rows()
            self._detect_objects(rows, cam, *(a[r] for a in objects), rng)
            seen_humans = self._detect_humans(rows, pose, cam, humans, uv[r, n:],
                                              seen[r, n:], *(a[r] for a in people), rng)
            self._false_positive(rows, cam, rng)
            visibility = visibility_ratio(rows.cls, seen_humans, self.num_humans)
            m = len(rows.cls)
            out.append(FrameObservation(
                robot=robot, frame=frame, t_s=t_s, pose=np.asarray(pose).astype(np.float64),
                camera=cam, classes=np.asarray(rows.cls, dtype=np.int64).reshape(m),
                boxes_px=np.asarray(rows.box, dtype=np.float32).reshape(m, 4),
                confs=np.asarray(rows.conf, dtype=np.float32).reshape(m),
                tracks=np.asarray(rows.track, dtype=np.int64).reshape(m),
                colors=np.asarray(rows.color, dtype=np.float32).reshape(m, 3),
                keypoints=rows.kps, visibility=float(visibility)))
        return out

    def _object_odds(self, poses: np.ndarray, cam: CameraModel, depth: np.ndarray,
                     seen: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per camera and object: whether it may be detected (seen enough, boxed), its box and
        its detection probability, from its sample points' depth and whether each is in view
        and in sight ((R, O) bool, (R, O, 4), (R, O))."""
        r, (n_obj, n_pts, _) = len(poses), self.obj_points.shape
        vis_frac = seen.reshape(r, n_obj, n_pts).mean(axis=2)
        centre_depth = depth.reshape(r, n_obj, n_pts)[:, :, n_pts - 2]
        boxes, ok = _boxes_from_corners(self.obj_corners, poses, cam)
        p = self.obj_base_p * self._p_seen(vis_frac, centre_depth, boxes, self.cfg.half_range_m)
        return (vis_frac >= self.cfg.min_visible) & ok, boxes, p

    def _detect_objects(self, rows: _Rows, cam: CameraModel, may: np.ndarray, boxes: np.ndarray,
                        p_all: np.ndarray, rng: np.random.Generator) -> None:
        """The static objects that may be detected (``_object_odds``), drawn."""
        for i in np.flatnonzero(may):
            p = p_all[i]
            if rng.random() >= p:
                continue
            conf = scalar.clip(0.35 + 0.6 * p * self.cfg.quality + rng.normal(0.0, 0.05),
                               0.05, 0.99)
            rows.add(self.obj_cls[i], self._jitter(boxes[i], cam, rng), conf, -1,
                     np.clip(self.obj_colors[i] + rng.normal(0, 0.04, 3), 0, 1))

    def _human_odds(self, poses: np.ndarray, cam: CameraModel, humans: list[HumanState],
                    uv: np.ndarray, depth: np.ndarray, seen: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per camera and worker: whether they may be detected (seen enough, boxed), their
        box and detection probability ((R, H) bool, (R, H, 4), (R, H)), from their body
        points' (``_BODY_POINTS`` each, worker after worker) projection, depth and whether
        each is in view and in sight."""
        r, k = len(poses), len(humans)
        vis_frac = seen.reshape(r, k, _BODY_POINTS).mean(axis=2)
        front = depth.reshape(r, k, _BODY_POINTS) > 0.3
        boxes, boxed = _boxes_from_uv(uv.reshape(r, k, _BODY_POINTS, 2), front, cam)
        xy = np.array([h.xy for h in humans], dtype=np.float64).reshape(k, 2)
        dist = np.hypot(xy[:, 0] - poses[:, 0, None], xy[:, 1] - poses[:, 1, None])
        # People are the class a detector is best at, even half hidden.
        p = 0.99 * self._p_seen(vis_frac, dist, boxes, self.cfg.human_half_range_m, 0.35)
        return (vis_frac >= self.cfg.min_visible) & boxed, boxes, p

    def _detect_humans(self, rows: _Rows, pose: np.ndarray, cam: CameraModel,
                       humans: list[HumanState], uv: np.ndarray, seen: np.ndarray,
                       may: np.ndarray, boxes: np.ndarray, p_all: np.ndarray,
                       rng: np.random.Generator) -> int:
        """The workers that may be detected (``_human_odds``) drawn, with their keypoints;
        returns how many. ``uv``, ``seen``: their body points' pixels and whether each is
        in view and in sight."""
        seen_humans = 0
        for k in np.flatnonzero(may):
            h, p = humans[k], float(p_all[k])
            if rng.random() >= p:
                continue
            seen_humans += 1
            conf = scalar.clip(0.4 + 0.58 * p * self.cfg.quality + rng.normal(0.0, 0.04),
                               0.05, 0.99)
            jbox = self._jitter(boxes[k], cam, rng)
            rows.add(int(ObjectClass.HUMAN), jbox, conf, h.id,
                     np.clip(np.asarray(h.color) + rng.normal(0, 0.05, 3), 0, 1))
            body = slice(k * _BODY_POINTS, k * _BODY_POINTS + NUM_KEYPOINTS)
            rows.kps[h.id] = self._keypoints(h, pose, cam, uv[body], seen[body], jbox, rng)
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
        """Detection probability of K things: (K,) visible shares, ranges, (K, 4) boxes (or
        any leading shape instead of K)."""
        q = self.cfg.quality
        p_vis = np.clip((vis_frac - self.cfg.min_visible) /
                        (full_visible - self.cfg.min_visible), 0.0, 1.0)
        p_dist = 1.0 / (1.0 + np.exp((dist_m - half_range_m) / 1.5))
        size = np.minimum(boxes[..., 3] - boxes[..., 1], boxes[..., 2] - boxes[..., 0])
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
    """Pinhole projection of world points (P, 3): pixels (P, 2) and depth along the axis (P,);
    from R poses (R, 3) at once: (R, P, 2) and (R, P)."""
    poses = np.asarray(pose)
    if poses.ndim == 1:
        uv, depth = project(points, poses[None], cam)
        return uv[0], depth[0]
    # The sines of each pose on its own, as a single camera's projection takes them.
    c = np.array([np.cos(p[2]) for p in poses])[:, None]
    s = np.array([np.sin(p[2]) for p in poses])[:, None]
    dx = points[:, 0] - poses[:, 0, None]
    dy = points[:, 1] - poses[:, 1, None]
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
        return ((depth > 0.3) & (depth < cam.range_m) & (uv[..., 0] >= 0) &
                (uv[..., 0] < cam.width_px) & (uv[..., 1] >= 0) & (uv[..., 1] < cam.height_px))


def _boxes_from_corners(corners: np.ndarray, pose: np.ndarray, cam: CameraModel
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The boxes of many objects at once: (K, C, 3) corners -> (K, 4) boxes and (K,)
    whether each has one (corners in front of the camera spanning at least 2 px); from R
    poses (R, 3) at once: (R, K, 4) and (R, K)."""
    k, c, _ = corners.shape
    uv, d = project(corners.reshape(-1, 3), pose, cam)
    lead = uv.shape[:-2]
    return _boxes_from_uv(uv.reshape(*lead, k, c, 2), (d > 0.3).reshape(*lead, k, c), cam)


def _boxes_from_uv(uv: np.ndarray, front: np.ndarray, cam: CameraModel
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The boxes of things from their points' pixels (..., C, 2) and whether each point is in
    front of the camera (..., C): (..., 4) boxes, clipped to the image, and (...,) whether a
    thing has one (points in front spanning at least 2 px each way)."""
    lo = np.where(front[..., None], uv, np.inf).min(axis=-2)
    hi = np.where(front[..., None], uv, -np.inf).max(axis=-2)
    limit = np.array([cam.width_px - 1, cam.height_px - 1], dtype=np.float64)
    lo, hi = np.clip(lo, 0, limit), np.clip(hi, 0, limit)
    ok = front.any(axis=-1) & (hi[..., 0] - lo[..., 0] >= 2) & (hi[..., 1] - lo[..., 1] >= 2)
    return np.concatenate([lo, hi], axis=-1), ok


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
