"""The ROS 2 input in process: what the sim publishes becomes, in the peer, the FrameMsg the
native path carries (images: byte for byte but the publication time; detections: the same
rows without keypoints and colours), also from TF and JPEG; mismatches are refused."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from codec import decode_frame
from peer.ros2_input import (
    CAMERA_INFO_TOPIC,
    COMPRESSED_TOPIC,
    DETECTIONS_TOPIC,
    IMAGE_TOPIC,
    POSE_TOPIC,
    TF_TOPIC,
    Ros2Input,
    Ros2InputConfig,
)
from ros2link import messages as M
from ros2link import types as T
from ros2link.attachment import Attachment
from ros2link.keys import topic_key
from sim_bridge.bridge import frame_msg


def _frames(detector: str, n: int = 4):
    from sim_bridge.episodes import EpisodeSpec

    w = EpisodeSpec(robots=2, detector=detector).world()
    out = [w.reset(seed=0)]
    out += [w.step() for _ in range(n - 1)]
    return out


class Feed:
    def __init__(self, inp: Ros2Input) -> None:
        self.inp, self.seq = inp, 0

    def send(self, relative: str, typename: str, msg, ts_ns: int = 1_700_000_000_000_000_000):
        self.seq += 1
        raw = msg if isinstance(msg, bytes) else T.serialize(msg, typename)
        att = Attachment(self.seq, ts_ns, b"g" * 16).encode()
        return self.inp.on_sample(relative, topic_key(0, f"/r1/{relative}", typename), raw, att)


def _camera_and_pose(feed: Feed, obs) -> None:
    t, cam = obs.t_s, obs.camera
    feed.send(CAMERA_INFO_TOPIC, T.CAMERA_INFO, M.camera_info_msg(
        t, "c", cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, cam.width_px, cam.height_px))
    feed.send(POSE_TOPIC, T.POSE_STAMPED, M.pose_msg(t, *(float(v) for v in obs.pose)))


def test_images_give_the_native_frame_message():
    rejects: list[tuple] = []
    inp = Ros2Input(Ros2InputConfig("/r1", input="images"), "r1",
                    lambda *a: rejects.append(a))
    feed = Feed(inp)
    for wf in _frames("pixels"):
        obs = wf.observations[0]
        _camera_and_pose(feed, obs)
        out = feed.send(IMAGE_TOPIC, T.IMAGE, M.image_msg(obs.t_s, "c", obs.image))
        assert len(out) == 1 and out[0][1] == (b"g" * 16).hex()
        got = decode_frame(out[0][0]).to_wire()
        want = frame_msg(obs, ts=got["ts"]).to_wire()
        assert got == want
    assert not rejects


def test_detections_tf_and_jpeg():
    rejects: list[tuple] = []
    det_in = Ros2Input(Ros2InputConfig("/r1", input="detections"), "r1",
                       lambda *a: rejects.append(a))
    feed = Feed(det_in)
    for wf in _frames("geometric", 3):
        obs = wf.observations[0]
        t, cam = obs.t_s, obs.camera
        feed.send(CAMERA_INFO_TOPIC, T.CAMERA_INFO, M.camera_info_msg(
            t, "c", cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, cam.width_px, cam.height_px))
        x, y, yaw = (float(v) for v in obs.pose)
        feed.send(TF_TOPIC, T.TF_MESSAGE, _tf(t, x, y, yaw))
        out = feed.send(DETECTIONS_TOPIC, T.DETECTION2D_ARRAY, M.detections_msg(
            t, "c", obs.classes, obs.boxes_px, obs.confs, obs.tracks))
        assert len(out) == 1
        got, want = decode_frame(out[0][0]), frame_msg(obs)
        assert got.frame == wf.frame and np.allclose(got.pose, want.pose, atol=1e-5)
        assert (got.cls == want.cls).all() and np.allclose(got.box, want.box, atol=1e-3)
        assert np.allclose(got.conf, want.conf) and got.vis == pytest.approx(want.vis)
        assert got.kp == {}  # a Detection2DArray carries no keypoints
    assert not rejects

    img_in = Ros2Input(Ros2InputConfig("/r1", input="images"), "r1",
                       lambda *a: rejects.append(a))
    feed = Feed(img_in)
    obs = _frames("pixels", 1)[0].observations[0]
    _camera_and_pose(feed, obs)
    ok, jpg = cv2.imencode(".jpg", obs.image)
    assert ok
    comp = T.msg_class(T.COMPRESSED_IMAGE)(header=M.header(obs.t_s, "c"), format="jpeg",
                                           data=np.frombuffer(jpg.tobytes(), np.uint8))
    assert len(feed.send(COMPRESSED_TOPIC, T.COMPRESSED_IMAGE, comp)) == 1
    comp.format, comp.header = "png", M.header(obs.t_s + 0.1, "c")  # the next slot
    obs.t_s += 0.1
    _camera_and_pose(feed, obs)
    assert feed.send(COMPRESSED_TOPIC, T.COMPRESSED_IMAGE, comp) == []
    assert [r[0] for r in rejects] == ["ros2_encoding"]


def test_rgb8_is_read_in_its_channel_order_and_a_missing_attachment_refused():
    rejects: list[tuple] = []
    inp = Ros2Input(Ros2InputConfig("/r1", input="images"), "r1",
                    lambda *a: rejects.append(a))
    feed = Feed(inp)
    obs = _frames("pixels", 1)[0].observations[0]
    _camera_and_pose(feed, obs)
    rgb = M.image_msg(obs.t_s, "c", obs.image[:, :, ::-1], "rgb8")
    (payload, _), = feed.send(IMAGE_TOPIC, T.IMAGE, rgb)
    assert decode_frame(payload).to_wire()["cls"] == frame_msg(obs).to_wire()["cls"]
    key = topic_key(0, "/r1/camera/image_raw", T.IMAGE)
    assert inp.on_sample(IMAGE_TOPIC, key, T.serialize(rgb, T.IMAGE), None) == []
    assert [r[0] for r in rejects] == ["ros2_attachment"]


def _tf(t: float, x: float, y: float, yaw: float):
    C = T.msg_class
    tr = C("geometry_msgs/msg/Transform")(
        translation=C("geometry_msgs/msg/Vector3")(x=x, y=y, z=0.0),
        rotation=C("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                   w=math.cos(yaw / 2)))
    ts = C("geometry_msgs/msg/TransformStamped")(header=M.header(t, "map"),
                                                 child_frame_id="base_link", transform=tr)
    return C(T.TF_MESSAGE)(transforms=[ts])


def test_a_camera_faster_than_the_frame_rate_gives_one_frame_per_slot():
    rejects: list[tuple] = []
    inp = Ros2Input(Ros2InputConfig("/r1", input="detections"), "r1",
                    lambda *a: rejects.append(a))
    feed = Feed(inp)
    obs = _frames("geometric", 1)[0].observations[0]
    out = []
    for dt in (0.0, 0.033, 0.066, 0.1):  # 30 Hz: slots 0, 0, 1, 1
        t = obs.t_s + dt
        cam = obs.camera
        feed.send(CAMERA_INFO_TOPIC, T.CAMERA_INFO, M.camera_info_msg(
            t, "c", cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, cam.width_px, cam.height_px))
        feed.send(POSE_TOPIC, T.POSE_STAMPED, M.pose_msg(t, *(float(v) for v in obs.pose)))
        out += feed.send(DETECTIONS_TOPIC, T.DETECTION2D_ARRAY, M.detections_msg(
            t, "c", obs.classes, obs.boxes_px, obs.confs, obs.tracks))
    assert [decode_frame(p).frame for p, _ in out] == [0, 1] and inp.same_slot == 2
    assert not rejects


def test_bench_times_each_stage_of_the_input():
    import argparse

    from peer.bench_ros2 import measure_ros2_input

    r = measure_ros2_input(argparse.Namespace(ros2_frames=2, seed=0))
    assert r["frames"] == 2 and r["image_px"] == [320, 240]
    for stage in ("detections", "images", "pixel_detect", "intent_cdr"):
        assert r["stages"][stage]["p50"] > 0, stage
