"""FrameMsg: one camera frame's detections, keypoints, pose and camera for one robot.

Key: swarm/<fleet>/sim/<robot>/frame. Detections are struct-of-arrays over M rows, M given
by `cls`; `track` is the camera's own detection/track id (no meaning to other robots); `kp`
maps the row index of a person detection to its 17 COCO keypoints (x_px, y_px, conf).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from codec.base import WireMessage
from codec.check import (
    F32,
    I64,
    check_f32,
    check_float,
    check_i64,
    check_int,
    check_unit,
    is_id,
    is_int,
)
from codec.constants import (
    BOX_DIMS,
    CAMERA_DIMS,
    COLOR_DIMS,
    KEYPOINT_DIMS,
    MAX_CLASS_ID,
    MAX_DETECTIONS,
    MAX_FRAME,
    MAX_HUMAN_ID,
    MAX_KEYPOINT_SETS,
    NO_TRACK,
    NUM_KEYPOINTS,
    PERSON_CLASS,
    POSE_DIMS,
    SCHEMA_VERSION,
)
from codec.errors import fail
from codec.wire import (
    as_map,
    decode_with,
    expect_keys,
    f32_bin,
    get_array,
    get_f32,
    get_float,
    get_int,
    get_int_array,
    get_str,
    open_message,
    pack,
)

_KEYS = (
    "v",
    "robot",
    "frame",
    "ts",
    "t",
    "pose",
    "cam",
    "cls",
    "box",
    "conf",
    "track",
    "color",
    "kp",
    "vis",
)
_KP_KEYS = ("det", "kp")
_KP_SHAPE = (NUM_KEYPOINTS, KEYPOINT_DIMS)
# cam = fx, fy, cx, cy, width_px, height_px, mount_height_m, range_m
_CAM_NAMES = ("fx", "fy", "cx", "cy", "width_px", "height_px", "mount_height_m", "range_m")


def _no_ints() -> I64:
    return np.zeros(0, dtype=np.int64)


def _no_floats() -> F32:
    return np.zeros(0, dtype=np.float32)


def _no_boxes() -> F32:
    return np.zeros((0, BOX_DIMS), dtype=np.float32)


def _no_colors() -> F32:
    return np.zeros((0, COLOR_DIMS), dtype=np.float32)


@dataclass(frozen=True, slots=True, eq=False)
class FrameMsg(WireMessage):
    """What `robot`'s camera and detector saw at `frame` (sensor time `t` s).

    pose (3,) x_m, y_m, yaw_rad; cam (8,) fx, fy, cx, cy, width_px, height_px,
    mount_height_m, range_m; cls (M,) int64 class ids 0..255; box (M, 4) x1, y1, x2, y2 px;
    conf (M,) in [0, 1]; track (M,) int64, the camera's own detection/track id (-1 for
    objects or none; no meaning to other robots); color (M, 3) mean RGB in [0, 1];
    kp {row index of a person detection: (17, 3) x_px, y_px, conf};
    vis: visibility ratio in [0, 1].
    """

    KIND: ClassVar[str] = "frame"

    robot: str
    frame: int
    ts: float
    t: float
    pose: F32
    cam: F32
    cls: I64 = field(default_factory=_no_ints)
    box: F32 = field(default_factory=_no_boxes)
    conf: F32 = field(default_factory=_no_floats)
    track: I64 = field(default_factory=_no_ints)
    color: F32 = field(default_factory=_no_colors)
    kp: dict[int, F32] = field(default_factory=dict)
    vis: float = 0.0
    v: int = field(default=SCHEMA_VERSION, kw_only=True)

    def __post_init__(self) -> None:
        self._check_header()
        self._set("t", check_float(self.t, "frame.t", 0.0))
        self._set("pose", check_f32(self.pose, "frame.pose", (POSE_DIMS,)))
        self._set("cam", _check_camera(self.cam))
        cls = check_i64(self.cls, "frame.cls", 0, MAX_CLASS_ID, max_len=MAX_DETECTIONS)
        m = len(cls)
        self._set("cls", cls)
        self._set("box", _check_boxes(self.box, m))
        self._set("conf", check_f32(self.conf, "frame.conf", (m,), 0.0, 1.0))
        self._set("track", check_i64(self.track, "frame.track", NO_TRACK, MAX_HUMAN_ID, length=m))
        self._set("color", check_f32(self.color, "frame.color", (m, COLOR_DIMS), 0.0, 1.0))
        self._set("kp", _check_keypoints(self.kp, cls))
        self._set("vis", check_unit(self.vis, "frame.vis"))

    @property
    def num_detections(self) -> int:
        """M, the number of detections."""
        return len(self.cls)

    def to_wire(self) -> dict[str, Any]:
        return _wire_map(self.v, self.robot, self.frame, self.ts, self.t, self.pose, self.cam,
                         self.cls.tolist(), self.box, self.conf, self.track.tolist(),
                         self.color, self.kp, self.vis)


def _wire_map(v: int, robot: str, frame: int, ts: float, t: float, pose: F32, cam: F32,
              cls: list[int], box: F32, conf: F32, track: list[int], color: F32,
              kp: dict[int, F32], vis: float) -> dict[str, Any]:
    """The msgpack map of a frame (field order fixed, header first): of a FrameMsg and of
    ``encode_frame``'s quick path alike."""
    return {
        "v": v,
        "robot": robot,
        "frame": frame,
        "ts": ts,
        "t": t,
        "pose": f32_bin(pose),
        "cam": f32_bin(cam),
        "cls": cls,
        "box": f32_bin(box),
        "conf": f32_bin(conf),
        "track": track,
        "color": f32_bin(color),
        "kp": [{"det": d, "kp": f32_bin(kp[d])} for d in sorted(kp)],
        "vis": vis,
    }


def encode_frame(*, robot: str, frame: int, ts: float, t: float, pose: F32, cam: F32,
                 cls: I64, box: F32, conf: F32, track: I64, color: F32, kp: dict[int, F32],
                 vis: float) -> bytes:
    """``encode(FrameMsg(...))`` of the same fields, byte for byte, for a producer that
    builds one frame per camera per tick (the sim bridge): fields already of the wire's
    types (Python int / float, float32 and int64 arrays of the right shapes) pass one
    vectorised check of the constructor's rules instead of its field-by-field one and
    encode's second pass. Anything else, or anything the check refuses, goes the full way:
    a bad frame raises the constructor's CodecError, never reaches the wire."""
    if _quick_ok(robot, frame, ts, t, pose, cam, cls, box, conf, track, color, kp, vis):
        return pack(_wire_map(SCHEMA_VERSION, robot, frame, ts, t, pose, cam, cls.tolist(),
                              box, conf, track.tolist(), color, kp, vis), FrameMsg.KIND)
    msg = FrameMsg(robot=robot, frame=frame, ts=ts, t=t, pose=pose, cam=cam, cls=cls, box=box,
                   conf=conf, track=track, color=color, kp=kp, vis=vis)
    return pack(msg.to_wire(), FrameMsg.KIND)


def _f32(a: object, shape: tuple[int, ...]) -> bool:
    return type(a) is np.ndarray and a.dtype == np.float32 and a.shape == shape


def _i64(a: object, m: int) -> bool:
    return type(a) is np.ndarray and a.dtype == np.int64 and a.shape == (m,)


def _quick_ok(robot: object, frame: object, ts: object, t: object, pose: object, cam: object,
              cls: object, box: object, conf: object, track: object, color: object,
              kp: object, vis: object) -> bool:
    """True when the fields satisfy every rule of FrameMsg's constructor and are already of
    the types it would normalise them to (so the wire map needs no conversion)."""
    if not is_id(robot):
        return False
    if type(frame) is not int or not 0 <= frame <= MAX_FRAME:
        return False
    if type(ts) is not float or type(t) is not float or type(vis) is not float:
        return False
    if not (0.0 <= ts < math.inf and 0.0 <= t < math.inf and 0.0 <= vis <= 1.0):
        return False  # (NaN fails the comparisons)
    if type(cls) is not np.ndarray or cls.dtype != np.int64 or cls.ndim != 1:
        return False
    m = len(cls)
    if m > MAX_DETECTIONS or not (_f32(pose, (POSE_DIMS,)) and _f32(cam, (CAMERA_DIMS,))
                                  and _f32(box, (m, BOX_DIMS)) and _f32(conf, (m,))
                                  and _i64(track, m) and _f32(color, (m, COLOR_DIMS))):
        return False
    if type(kp) is not dict or len(kp) > MAX_KEYPOINT_SETS:
        return False
    for d, k in kp.items():
        if type(d) is not int or not 0 <= d < m or cls[d] != PERSON_CLASS \
                or not _f32(k, _KP_SHAPE):
            return False
    kps = list(kp.values())
    if not np.isfinite(np.concatenate([pose, cam, box.ravel(), *(k.ravel() for k in kps)])).all():
        return False
    units = np.concatenate([conf, color.ravel(), *(k[:, 2] for k in kps)])
    if units.size and not (units.min() >= 0.0 and units.max() <= 1.0):
        return False
    c = cam.tolist()
    if not (min(c[0], c[1], c[4], c[5], c[7]) > 0 and c[4].is_integer() and c[5].is_integer()
            and c[6] >= 0):
        return False
    return not m or bool(cls.min() >= 0 and cls.max() <= MAX_CLASS_ID
                         and track.min() >= NO_TRACK and track.max() <= MAX_HUMAN_ID
                         and (box[:, 0] <= box[:, 2]).all() and (box[:, 1] <= box[:, 3]).all())


def _check_camera(value: object) -> F32:
    cam = check_f32(value, "frame.cam", (CAMERA_DIMS,))
    c = dict(zip(_CAM_NAMES, cam.tolist(), strict=True))
    for name in ("fx", "fy", "width_px", "height_px", "range_m"):
        if not c[name] > 0:
            raise fail("range", f"frame.cam.{name}", f"expected > 0, got {c[name]}")
    for name in ("width_px", "height_px"):
        if not float(c[name]).is_integer():
            raise fail("range", f"frame.cam.{name}", f"expected a whole number, got {c[name]}")
    if c["mount_height_m"] < 0:
        raise fail("range", "frame.cam.mount_height_m", f"expected >= 0, got {c['mount_height_m']}")
    return cam


def _check_boxes(value: object, m: int) -> F32:
    box = check_f32(value, "frame.box", (m, BOX_DIMS))
    bad = (box[:, 0] > box[:, 2]) | (box[:, 1] > box[:, 3])
    if bad.any():
        i = int(np.argmax(bad))
        raise fail("range", f"frame.box[{i}]", f"expected x1 <= x2 and y1 <= y2, got {box[i]}")
    return box


def _check_keypoints(value: object, cls: I64) -> dict[int, F32]:
    if not isinstance(value, dict):
        raise fail("schema", "frame.kp", f"expected dict, got {type(value).__name__}")
    if len(value) > MAX_KEYPOINT_SETS:
        raise fail(
            "size", "frame.kp", f"expected at most {MAX_KEYPOINT_SETS} sets, got {len(value)}"
        )
    out: dict[int, F32] = {}
    for det, kp in value.items():
        if not is_int(det):
            raise fail("schema", "frame.kp", f"expected int det rows, got {type(det).__name__}")
        d = check_int(det, "frame.kp.det", 0, max(len(cls) - 1, 0))
        if len(cls) == 0 or int(cls[d]) != PERSON_CLASS:
            got = "no detections" if len(cls) == 0 else f"class {int(cls[d])}"
            raise fail("range", "frame.kp.det", f"expected the row of a person (class 0), "
                       f"got row {d} ({got})")
        arr = check_f32(kp, f"frame.kp[{d}]", _KP_SHAPE)
        conf = arr[:, 2]
        if ((conf < 0) | (conf > 1)).any():
            j = int(np.argmax((conf < 0) | (conf > 1)))
            raise fail("range", f"frame.kp[{d}]", f"expected conf in [0, 1], got {conf[j]} at {j}")
        out[d] = arr
    return dict(sorted(out.items()))


def _keypoints_from_wire(items: list[Any]) -> dict[int, F32]:
    out: dict[int, F32] = {}
    last: int | None = None
    for i, item in enumerate(items):
        where = f"frame.kp[{i}]"
        m = as_map(item, where)
        expect_keys(m, where, _KP_KEYS)
        det = get_int(m, "det", where)
        if last is not None and det <= last:
            raise fail("range", f"{where}.det",
                       f"expected distinct, increasing det rows, got {det} after {last}")
        last = det
        out[det] = get_f32(m, "kp", where, _KP_SHAPE)
    return out


def _from_map(m: dict[Any, Any]) -> FrameMsg:
    w = "frame"
    open_message(m, w, _KEYS)
    cls = get_int_array(m, "cls", w, MAX_DETECTIONS)
    n = len(cls)
    return FrameMsg(
        robot=get_str(m, "robot", w),
        frame=get_int(m, "frame", w),
        ts=get_float(m, "ts", w),
        t=get_float(m, "t", w),
        pose=get_f32(m, "pose", w, (POSE_DIMS,)),
        cam=get_f32(m, "cam", w, (CAMERA_DIMS,)),
        cls=cls,
        box=get_f32(m, "box", w, (n, BOX_DIMS)),
        conf=get_f32(m, "conf", w, (n,)),
        track=get_int_array(m, "track", w, MAX_DETECTIONS),
        color=get_f32(m, "color", w, (n, COLOR_DIMS)),
        kp=_keypoints_from_wire(get_array(m, "kp", w, MAX_KEYPOINT_SETS)),
        vis=get_float(m, "vis", w),
        v=m["v"],
    )


def decode_frame(payload: bytes) -> FrameMsg:
    """Decode and validate a frame payload; raises CodecError on anything wrong."""
    return decode_with("frame", payload, _from_map)
