"""Bad ROS 2 input to a running peer (``--ros2-input images``): an unsupported encoding, a
truncated CDR payload, an image whose size disagrees with its CameraInfo, a stale pose and a
wrong type on a known topic are each refused and counted (info's rejected_by_reason) while the
peer goes on deciding the good frames."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from ros2link import messages as M
from ros2link import types as T
from ros2link.keys import topic_key
from ros2link.node import Ros2Node
from tests.peer.procs import endpoint, free_port, open_session, peer_argv, poll_until, spawn

pytestmark = pytest.mark.timeout(120)

BAD = {4: "ros2_encoding", 6: "ros2_cdr", 8: "ros2_size", 10: "ros2_stale_pose",
       12: "ros2_type"}


def _world_frames(n: int):
    from sim_bridge.episodes import EpisodeSpec

    w = EpisodeSpec(robots=1, detector="pixels").world()
    wf = w.reset(seed=0)  # r1 sees the worker in every frame
    out = []
    for k in range(n):
        if k:
            wf = w.step()
        out.append(wf.observations[0])
    return out


def _info(session) -> dict:
    for r in session.get("swarm/default/robot/r1/info", timeout=2.0):
        if r.ok is not None:
            return json.loads(r.ok.payload.to_string())
    return {}


def test_bad_ros2_input_is_counted_and_the_peer_keeps_deciding(bank_path, log_dir):
    frames = _world_frames(18)
    port = free_port()
    peer = spawn("r1-ros2", peer_argv("r1", listen=endpoint(port), weights=bank_path,
                                       extra=["--ros2-input", "images",
                                              # no good frame dropped late on a busy machine
                                              "--late-frames", "15"]), log_dir)
    session = None
    try:
        peer.wait_for(lambda ev: any(e["event"] == "start" for e in ev), 60)
        session = open_session(endpoint(port))
        node = Ros2Node(session, 0, "/r1", "test_camera")
        info_pub = node.publisher("camera/camera_info", T.CAMERA_INFO)
        pose_pub = node.publisher("pose", T.POSE_STAMPED)
        img_pub = node.publisher("camera/image_raw", T.IMAGE)
        wrong = session.declare_publisher(topic_key(0, "/r1/camera/image_raw", T.CAMERA_INFO))
        time.sleep(0.5)  # routes to the peer's subscribers
        for k, obs in enumerate(frames):
            t, cam = obs.t_s, obs.camera
            info = M.camera_info_msg(t, "c", cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px,
                                     cam.width_px, cam.height_px)
            info_pub.put(info)
            x, y, yaw = (float(v) for v in obs.pose)
            pose_pub.put(M.pose_msg(t - 1.0 if BAD.get(k) == "ros2_stale_pose" else t,
                                    x, y, yaw))
            img = M.image_msg(t, "c", obs.image)
            bad = BAD.get(k)
            if bad == "ros2_encoding":
                img.encoding = "yuv422"
            elif bad == "ros2_size":
                img = M.image_msg(t, "c", obs.image[::2, ::2])
            if bad == "ros2_cdr":
                img_pub.put_cdr(T.serialize(img, T.IMAGE)[:5000])
            elif bad == "ros2_type":
                wrong.put(T.serialize(info, T.CAMERA_INFO),
                          attachment=bytes(33))
            else:
                img_pub.put(img)
            time.sleep(0.2)  # 5 Hz: the peer's pixel detector keeps up on a loaded machine
        good = [round(o.t_s * 10) for k, o in enumerate(frames) if k not in BAD]

        def decided() -> set[int]:
            return {e["frame"] for e in peer.kind("decision")}

        poll_until(lambda: decided() >= {f for f in good if f > 12} or None, 40)
        info = poll_until(lambda: (i := _info(session)).get("rejected_by_reason") and
                          all(r in i["rejected_by_reason"] for r in BAD.values()) and i, 10)
        for reason in BAD.values():
            assert info["rejected_by_reason"][reason] >= 1, info["rejected_by_reason"]
        assert not decided() & set(BAD), "a bad frame was decided"
        assert info["errors"] == 0
        assert info["ros2"]["taken"]["camera/image_raw"] >= len(good) + 2  # bad ones decode
        assert info["ros2"]["sent"]["intent"] >= len([f for f in good if f > 12])
        node.close()
        wrong.undeclare()
    finally:
        if session is not None:
            session.close()
        peer.stop()
    assert np.all([peer.p.returncode in (0, None)])
