"""A robot's own camera frames from ROS 2 topics (rmw_zenoh layout) instead of the sim's
FrameMsg: ``swarm peer --ros2-input detections|images`` (docs/ros2.md).

Under the robot's namespace it reads ``camera/camera_info`` (CameraInfo), ``pose``
(PoseStamped, map frame) or ``tf`` (TFMessage map -> base_link), and either ``detections``
(vision_msgs/Detection2DArray) or ``camera/image_raw`` (Image rgb8 / bgr8) and
``camera/image_raw/compressed`` (CompressedImage, JPEG), on which the peer runs its image
detector. A frame is the detections (or image) with the CameraInfo and the pose whose header
stamps lie within ``tolerance_ms`` of its own, in whichever order they arrive; once the pose
(or CameraInfo) stream has moved past a frame's stamp without one, the frame is refused: a
stale pose is no pose. The frame index is the
stamp's slot at ``rate_hz`` (robots with synchronised clocks agree on it); the publication
time ``ts`` is the attachment's source timestamp; the source followed (peer/follow.py) is the
publisher's gid. The result is a FrameMsg, so the rest of the peer is unchanged.

Every message refused is counted by reason (the guard's counters: info and summary).
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from codec import encode
from peer.image_detectors import (
    ImageDetector,
    image_detector_kind,
    image_detector_names,
    make_image_detector,
)
from ros2link.attachment import decode_attachment
from ros2link.keys import check_namespace, parse_topic_key
from ros2link.messages import planar, seconds, yaw_of
from ros2link.types import (
    CAMERA_INFO,
    COMPRESSED_IMAGE,
    DETECTION2D_ARRAY,
    IMAGE,
    POSE_STAMPED,
    TF_MESSAGE,
    Ros2TypeError,
    deserialize,
    type_hash,
)
from swarm.classes import ObjectClass
from swarm.observation import CameraModel, FrameObservation

log = logging.getLogger(__name__)

INPUTS = ("detections", "images")
# Topics relative to the robot's namespace.
CAMERA_INFO_TOPIC = "camera/camera_info"
IMAGE_TOPIC = "camera/image_raw"
COMPRESSED_TOPIC = "camera/image_raw/compressed"
POSE_TOPIC = "pose"
TF_TOPIC = "tf"
DETECTIONS_TOPIC = "detections"

# Rejection reasons (counted with the guard's, peer/guard.py).
R_TYPE = "ros2_type"  # a known topic carrying another type (or another definition of it)
R_CDR = "ros2_cdr"  # not a whole CDR message of its type (truncated, garbage)
R_ATTACHMENT = "ros2_attachment"  # no rmw_zenoh attachment
R_ENCODING = "ros2_encoding"  # an image encoding we do not read
R_SIZE = "ros2_size"  # image size disagreeing with itself or with its CameraInfo
R_STALE_POSE = "ros2_stale_pose"  # no pose within the tolerance of the frame's stamp
R_NO_CAMERA = "ros2_no_camera_info"  # no CameraInfo within the tolerance
R_VALUE = "ros2_value"  # a field out of range (class id, negative stamp, NaN pose, ...)
R_BACKLOG = "ros2_backlog"  # frames shed while waiting for the loop (peer/ros2_link.py)
REASONS = (R_TYPE, R_CDR, R_ATTACHMENT, R_ENCODING, R_SIZE, R_STALE_POSE, R_NO_CAMERA, R_VALUE,
           R_BACKLOG)
# Topics whose messages are frames (the others complete them).
FRAME_TOPICS = (DETECTIONS_TOPIC, IMAGE_TOPIC, COMPRESSED_TOPIC)
# Frames waiting for their pose or CameraInfo at most (then the oldest is refused).
MAX_PENDING = 4

ENCODINGS = ("rgb8", "bgr8")


@dataclass
class Ros2InputConfig:
    namespace: str
    domain: int = 0
    input: str = "detections"
    # The frame rate whose slots number the frames (frame = round(stamp_s * rate_hz)).
    rate_hz: float = 10.0
    # Largest stamp difference between a frame and its pose / CameraInfo.
    tolerance_ms: float = 50.0
    # What CameraInfo does not say: the camera's height above the floor and the detector's
    # range (the robot's calibration; defaults: the simulated robots' camera).
    camera_height_m: float = 1.4
    camera_range_m: float = 16.0
    # Workers expected in the scene (visibility's denominator, as the sim's detector has it).
    scene_workers: int = 1
    image_detector: str = "pixels"

    def __post_init__(self) -> None:
        check_namespace(self.namespace)
        if not 0 <= int(self.domain) <= 232:
            raise ValueError(f"--ros2-domain must be within 0..232, got {self.domain}")
        if self.input not in INPUTS:
            raise ValueError(f"--ros2-input must be one of {INPUTS}, got {self.input!r}")
        if not 0 < float(self.rate_hz) <= 1000:
            raise ValueError(f"--ros2-rate must be within (0, 1000] Hz, got {self.rate_hz}")
        if not 0 < float(self.tolerance_ms) <= 1000:
            raise ValueError(f"--ros2-tolerance-ms must be within (0, 1000], got "
                             f"{self.tolerance_ms}")
        if not (self.camera_height_m >= 0 and self.camera_range_m > 0):
            raise ValueError("camera height must be >= 0 m and range > 0 m")
        if int(self.scene_workers) < 1:
            raise ValueError(f"--scene-workers must be >= 1, got {self.scene_workers}")
        if self.input == "images" and \
                image_detector_kind(self.image_detector) not in image_detector_names():
            raise ValueError(f"image detector {self.image_detector!r}: expected one of "
                             f"{image_detector_names()}")

    @property
    def tolerance_s(self) -> float:
        return self.tolerance_ms / 1000.0

    def topics(self) -> dict[str, str]:
        """{relative topic: type} this input reads."""
        out = {CAMERA_INFO_TOPIC: CAMERA_INFO, POSE_TOPIC: POSE_STAMPED, TF_TOPIC: TF_MESSAGE}
        if self.input == "detections":
            out[DETECTIONS_TOPIC] = DETECTION2D_ARRAY
        else:
            out[IMAGE_TOPIC] = IMAGE
            out[COMPRESSED_TOPIC] = COMPRESSED_IMAGE
        return out


class Ros2InputError(ValueError):
    """A ROS 2 message refused, with the counter it goes to."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason


@dataclass
class _Primary:
    t: float
    typename: str
    msg: Any
    source: str
    ts: float


Reject = Callable[[str, str, str], None]  # (reason, kind, detail)


class Ros2Input:
    """Samples in (loop thread), FrameMsg payloads out: ``on_sample`` returns the frames
    completed by that sample as (payload, source) pairs for ``Engine.on_own_frames``."""

    def __init__(self, cfg: Ros2InputConfig, robot: str, reject: Reject,
                 detector: ImageDetector | None = None) -> None:
        self.cfg = cfg
        self.robot = robot
        self.reject = reject
        self.expected = cfg.topics()
        self.detector = detector
        if cfg.input == "images" and detector is None:
            self.detector = make_image_detector(cfg.image_detector,
                                                scene_workers=cfg.scene_workers)
        self.infos: deque[tuple[float, Any]] = deque(maxlen=32)
        self.poses: deque[tuple[float, tuple[float, float, float]]] = deque(maxlen=64)
        # Frames waiting for their pose or CameraInfo, oldest first.
        self.pending: list[_Primary] = []
        self.taken: dict[str, int] = {}
        # A camera faster than the frame rate: the first message of a slot is the frame, the
        # others of that slot are skipped (counted, not refused).
        self.last_slot: int | None = None
        self.same_slot = 0
        # Gaps in a publisher's sequence numbers: messages lost on the way (not refused).
        self._seqs: dict[tuple[str, bytes], int] = {}
        self.lost = 0

    # -- samples -----------------------------------------------------------------------------
    def on_sample(self, relative: str, key: str, payload: bytes,
                  attachment: bytes | None) -> list[tuple[bytes, str | None]]:
        try:
            return self._on_sample(relative, key, payload, attachment)
        except Ros2InputError as exc:
            self.reject(exc.reason, f"ros2 {relative}", str(exc))
            return []

    def _on_sample(self, relative: str, key: str, payload: bytes,
                   attachment: bytes | None) -> list[tuple[bytes, str | None]]:
        want = self.expected.get(relative)
        if want is None:
            raise Ros2InputError(R_TYPE, f"{key}: not a topic this input reads")
        try:
            got = parse_topic_key(key)
        except ValueError as exc:
            raise Ros2InputError(R_TYPE, str(exc)) from exc
        if got.typename != want or got.type_hash != type_hash(want):
            raise Ros2InputError(R_TYPE, f"{got.topic}: {got.typename} "
                                         f"{got.type_hash[:15]}..., expected {want} "
                                         f"{type_hash(want)[:15]}...")
        try:
            att = decode_attachment(attachment)
        except ValueError as exc:
            raise Ros2InputError(R_ATTACHMENT, f"{got.topic}: {exc}") from exc
        try:
            msg = deserialize(payload, want)
        except Ros2TypeError as exc:
            raise Ros2InputError(R_CDR, f"{got.topic}: {exc}") from exc
        self.taken[relative] = self.taken.get(relative, 0) + 1
        last = self._seqs.get((relative, att.gid))
        if last is not None and att.sequence_number > last + 1:
            self.lost += att.sequence_number - last - 1
        self._seqs[relative, att.gid] = att.sequence_number
        if want == CAMERA_INFO:
            self.infos.append((seconds(msg.header.stamp), msg))
        elif want == POSE_STAMPED:
            self._pose(seconds(msg.header.stamp), planar(msg.pose))
        elif want == TF_MESSAGE:
            for tf in msg.transforms:
                if tf.header.frame_id.strip("/") == "map" and \
                        tf.child_frame_id.strip("/") == "base_link":
                    tr = tf.transform.translation
                    self._pose(seconds(tf.header.stamp),
                               (tr.x, tr.y, yaw_of(tf.transform.rotation)))
        else:
            t = seconds(msg.header.stamp)
            if not (np.isfinite(t) and t >= 0):
                raise Ros2InputError(R_VALUE, f"{got.topic}: stamp {t}")
            slot = self.slot(t)
            if slot == self.last_slot or any(self.slot(q.t) == slot for q in self.pending):
                self.same_slot += 1
                return []
            self.pending.append(_Primary(t, want, msg, att.gid.hex(),
                                         att.source_timestamp_ns / 1e9))
            self.pending.sort(key=lambda q: q.t)
        return self._resolve()

    def slot(self, t: float) -> int:
        """The frame index of stamp ``t`` (s)."""
        return round(t * self.cfg.rate_hz)

    def _pose(self, t: float, xyyaw: tuple[float, float, float]) -> None:
        if not np.isfinite([t, *xyyaw]).all():
            raise Ros2InputError(R_VALUE, f"pose {xyyaw} at {t}")
        self.poses.append((t, tuple(float(v) for v in xyyaw)))

    # -- matching ----------------------------------------------------------------------------
    def _nearest(self, items: deque, t: float) -> Any:
        best = min(items, key=lambda it: abs(it[0] - t), default=None)
        if best is None or abs(best[0] - t) > self.cfg.tolerance_s:
            return None
        return best[1]

    def _resolve(self) -> list[tuple[bytes, str | None]]:
        """Frames whose pose and CameraInfo are here are finished; those whose pose or
        CameraInfo stream has moved past them (each stream comes in stamp order) are refused,
        as is the oldest when more than MAX_PENDING wait."""
        out: list[tuple[bytes, str | None]] = []
        for p in list(self.pending):
            info = self._nearest(self.infos, p.t)
            pose = self._nearest(self.poses, p.t)
            if info is not None and pose is not None:
                self.pending.remove(p)
                done = self._finish(p, info, pose)
                if done is not None:
                    out.append(done)
                continue
            no_camera = info is None and self._passed(self.infos, p.t)
            if no_camera or (pose is None and self._passed(self.poses, p.t)):
                self.pending.remove(p)
                self._expire(p, no_camera)
        while len(self.pending) > MAX_PENDING:
            p = self.pending.pop(0)
            self._expire(p, self._nearest(self.infos, p.t) is None)
        return out

    def _passed(self, items: deque, t: float) -> bool:
        return bool(items) and max(it[0] for it in items) > t + self.cfg.tolerance_s

    def _expire(self, p: _Primary, no_camera: bool) -> None:
        if no_camera:
            self.reject(R_NO_CAMERA, "ros2 frame", f"no CameraInfo within "
                        f"{self.cfg.tolerance_ms:g} ms of {p.t:.3f}")
        else:
            newest = max((t for t, _ in self.poses), default=None)
            self.reject(R_STALE_POSE, "ros2 frame", f"no pose within {self.cfg.tolerance_ms:g}"
                        f" ms of {p.t:.3f} (newest pose {newest})")

    def _finish(self, p: _Primary, info: Any,
                pose: tuple[float, float, float]) -> tuple[bytes, str | None] | None:
        self.last_slot = self.slot(p.t)
        try:
            obs = self._observation(p, info, np.asarray(pose, dtype=np.float64))
        except Ros2InputError as exc:
            self.reject(exc.reason, "ros2 frame", str(exc))
            return None
        from sim_bridge.bridge import frame_msg  # FrameObservation -> FrameMsg, as the sim does

        try:
            payload = encode(frame_msg(obs, ts=p.ts))
        except ValueError as exc:  # CodecError: a value the frame message refuses
            self.reject(R_VALUE, "ros2 frame", str(exc))
            return None
        return payload, p.source

    def _camera(self, info: Any) -> CameraModel:
        k = np.asarray(info.k, dtype=np.float64)
        if not (np.isfinite(k).all() and k[0] > 0 and k[4] > 0 and info.width > 0
                and info.height > 0):
            raise Ros2InputError(R_VALUE, f"CameraInfo k {k.tolist()}, {info.width}x{info.height}")
        return CameraModel(float(k[0]), float(k[4]), float(k[2]), float(k[5]), int(info.width),
                           int(info.height), self.cfg.camera_height_m, self.cfg.camera_range_m)

    def _observation(self, p: _Primary, info: Any, pose: np.ndarray) -> FrameObservation:
        cam = self._camera(info)
        frame = self.slot(p.t)
        if p.typename == DETECTION2D_ARRAY:
            return _from_detections(p.msg, self.robot, frame, p.t, pose, cam,
                                    self.cfg.scene_workers)
        image = self._image(p, cam)
        assert self.detector is not None
        return self.detector(self.robot, frame, p.t, pose, cam, image)

    def _image(self, p: _Primary, cam: CameraModel) -> np.ndarray:
        m = p.msg
        if p.typename == COMPRESSED_IMAGE:
            fmt = m.format.lower()
            if "jpeg" not in fmt and "jpg" not in fmt:
                raise Ros2InputError(R_ENCODING, f"compressed format {m.format!r}, expected jpeg")
            img = cv2.imdecode(np.asarray(m.data, dtype=np.uint8), cv2.IMREAD_COLOR)
            if img is None:
                raise Ros2InputError(R_ENCODING, "compressed image does not decode as JPEG")
        else:
            if m.encoding not in ENCODINGS:
                raise Ros2InputError(R_ENCODING, f"encoding {m.encoding!r}, expected one "
                                                 f"of {ENCODINGS}")
            h, w = int(m.height), int(m.width)
            if int(m.step) != 3 * w or len(m.data) != h * 3 * w:
                raise Ros2InputError(R_SIZE, f"image {w}x{h} step {m.step} with "
                                             f"{len(m.data)} bytes")
            img = np.asarray(m.data, dtype=np.uint8).reshape(h, w, 3)
            if m.encoding == "rgb8":
                img = img[:, :, ::-1]
        if img.shape[:2] != (cam.height_px, cam.width_px):
            raise Ros2InputError(R_SIZE, f"image {img.shape[1]}x{img.shape[0]}, "
                                         f"CameraInfo {cam.width_px}x{cam.height_px}")
        return np.ascontiguousarray(img)


def _from_detections(msg: Any, robot: str, frame: int, t: float, pose: np.ndarray,
                     cam: CameraModel, scene_workers: int) -> FrameObservation:
    """A Detection2DArray as an observation: its best hypothesis per detection (class id as a
    decimal string or an ObjectClass name), the box, the score, the id as the track. It
    carries no keypoints and no colours (zero); visibility from the classes, as the sim's."""
    from sim_bridge.detector import visibility_ratio

    cls, box, conf, track = [], [], [], []
    for d in msg.detections:
        if not d.results:
            continue
        best = max(d.results, key=lambda r: r.hypothesis.score)
        c = _class_id(best.hypothesis.class_id)
        cx, cy = d.bbox.center.position.x, d.bbox.center.position.y
        sx, sy = d.bbox.size_x, d.bbox.size_y
        b = [cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2]
        if not (np.isfinite(b).all() and sx >= 0 and sy >= 0):
            raise Ros2InputError(R_VALUE, f"detection box {b}")
        cls.append(c)
        box.append(b)
        conf.append(float(np.clip(best.hypothesis.score, 0.0, 1.0)))
        track.append(int(d.id) if d.id.isdigit() else -1)
    m = len(cls)
    humans = sum(1 for c in cls if c == int(ObjectClass.HUMAN))
    return FrameObservation(
        robot=robot, frame=frame, t_s=t, pose=pose, camera=cam,
        classes=np.asarray(cls, dtype=np.int64).reshape(m),
        boxes_px=np.asarray(box, dtype=np.float32).reshape(m, 4),
        confs=np.asarray(conf, dtype=np.float32).reshape(m),
        tracks=np.asarray(track, dtype=np.int64).reshape(m),
        colors=np.zeros((m, 3), np.float32), keypoints={},
        visibility=float(visibility_ratio(cls, humans, scene_workers)))


def _class_id(text: str) -> int:
    if text.isdigit() and int(text) < len(ObjectClass):
        return int(text)
    try:
        return int(ObjectClass[text.upper()])
    except KeyError:
        raise Ros2InputError(R_VALUE, f"class id {text!r}: not a swarm class") from None
