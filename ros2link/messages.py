"""Build and read the standard messages a camera-and-detector robot publishes (plain numpy
in and out; the swarm's own types stay out of this package)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ros2link.types import (
    CAMERA_INFO,
    DETECTION2D_ARRAY,
    IMAGE,
    MODE_CHANGE,
    POSE_STAMPED,
    WORKER_INTENT,
    msg_class,
)


def stamp(t_s: float) -> Any:
    """builtin_interfaces/Time of ``t_s`` seconds."""
    sec = math.floor(t_s)
    ns = round((t_s - sec) * 1e9)
    if ns >= 1_000_000_000:
        sec, ns = sec + 1, ns - 1_000_000_000
    return msg_class("builtin_interfaces/msg/Time")(sec=int(sec), nanosec=int(ns))


def seconds(t: Any) -> float:
    return float(t.sec) + float(t.nanosec) * 1e-9


def header(t_s: float, frame_id: str) -> Any:
    return msg_class("std_msgs/msg/Header")(stamp=stamp(t_s), frame_id=frame_id)


def image_msg(t_s: float, frame_id: str, image: np.ndarray, encoding: str = "bgr8") -> Any:
    """sensor_msgs/Image of an (H, W, 3) uint8 array in ``encoding``'s channel order."""
    img = np.ascontiguousarray(image, dtype=np.uint8)
    h, w = img.shape[:2]
    return msg_class(IMAGE)(header=header(t_s, frame_id), height=h, width=w, encoding=encoding,
                            is_bigendian=0, step=w * 3, data=img.reshape(-1))


def camera_info_msg(t_s: float, frame_id: str, fx: float, fy: float, cx: float, cy: float,
                    width: int, height: int) -> Any:
    """A pinhole CameraInfo without distortion."""
    k = np.array([fx, 0, cx, 0, fy, cy, 0, 0, 1], dtype=np.float64)
    p = np.array([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], dtype=np.float64)
    roi = msg_class("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0,
                                                         width=0, do_rectify=False)
    return msg_class(CAMERA_INFO)(header=header(t_s, frame_id), height=int(height),
                                  width=int(width), distortion_model="plumb_bob",
                                  d=np.zeros(5), k=k, r=np.eye(3).reshape(-1), p=p,
                                  binning_x=0, binning_y=0, roi=roi)


def pose_msg(t_s: float, x: float, y: float, yaw: float, frame_id: str = "map") -> Any:
    """geometry_msgs/PoseStamped of a planar pose (yaw about z)."""
    point = msg_class("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=0.0)
    q = msg_class("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                  w=math.cos(yaw / 2))
    pose = msg_class("geometry_msgs/msg/Pose")(position=point, orientation=q)
    return msg_class(POSE_STAMPED)(header=header(t_s, frame_id), pose=pose)


def yaw_of(q: Any) -> float:
    """The rotation about z of a geometry_msgs/Quaternion."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def planar(pose: Any) -> tuple[float, float, float]:
    """(x, y, yaw) of a geometry_msgs/Pose."""
    return float(pose.position.x), float(pose.position.y), yaw_of(pose.orientation)


def detections_msg(t_s: float, frame_id: str, cls: np.ndarray, box: np.ndarray,
                   conf: np.ndarray, track: np.ndarray) -> Any:
    """vision_msgs/Detection2DArray: one Detection2D per row (class id as a decimal string,
    box x1, y1, x2, y2 px as centre and size, id = the track id, "" for none)."""
    hd = header(t_s, frame_id)
    out = []
    for c, b, s, k in zip(np.asarray(cls).tolist(), np.asarray(box, np.float64).tolist(),
                          np.asarray(conf, np.float64).tolist(), np.asarray(track).tolist(),
                          strict=True):
        hyp = msg_class("vision_msgs/msg/ObjectHypothesisWithPose")(
            hypothesis=msg_class("vision_msgs/msg/ObjectHypothesis")(class_id=str(c), score=s),
            pose=_no_pose())
        centre = msg_class("vision_msgs/msg/Pose2D")(
            position=msg_class("vision_msgs/msg/Point2D")(x=(b[0] + b[2]) / 2,
                                                           y=(b[1] + b[3]) / 2), theta=0.0)
        bbox = msg_class("vision_msgs/msg/BoundingBox2D")(center=centre, size_x=b[2] - b[0],
                                                          size_y=b[3] - b[1])
        out.append(msg_class("vision_msgs/msg/Detection2D")(
            header=hd, results=[hyp], bbox=bbox, id="" if k < 0 else str(k)))
    return msg_class(DETECTION2D_ARRAY)(header=hd, detections=out)


def _no_pose() -> Any:
    pose = msg_class("geometry_msgs/msg/Pose")(
        position=msg_class("geometry_msgs/msg/Point")(x=0.0, y=0.0, z=0.0),
        orientation=msg_class("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0))
    return msg_class("geometry_msgs/msg/PoseWithCovariance")(pose=pose,
                                                              covariance=np.zeros(36))


def worker_intent_msg(t_s: float, robot: str, worker: int, frame: int, pred: int,
                      mode: str, robots: list[str], weights: np.ndarray) -> Any:
    w = np.clip(np.asarray(weights, dtype=np.float64), 0.0, None)
    total = float(w.sum())
    probs = (w / total if total > 0 else np.full(len(w), 1.0 / max(len(w), 1)))
    return msg_class(WORKER_INTENT)(
        header=header(t_s, robot), worker_id=int(worker), frame=int(frame),
        predicted_station=int(pred), confidence=float(probs[int(pred)]), mode=mode,
        robots=list(robots), station_probabilities=probs.astype(np.float32))


def mode_change_msg(t_s: float, robot: str, worker: int, frame: int, old: str, new: str,
                    robots: list[str]) -> Any:
    return msg_class(MODE_CHANGE)(header=header(t_s, robot), worker_id=int(worker),
                                  frame=int(frame), from_mode=old, to_mode=new,
                                  robots=list(robots))
