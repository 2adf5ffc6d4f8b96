"""``swarm bench`` ``ros2_input_us``: what the ROS 2 input costs a peer per frame (docs/ros2.md).

On ``--ros2-frames`` frames of a one-robot pixel world, already serialised as the sim
publishes them (CDR, keys, attachments), the time of ``Ros2Input.on_sample`` for a whole
frame: ``detections`` (CameraInfo + PoseStamped + Detection2DArray -> FrameMsg), ``images``
(CameraInfo + PoseStamped + Image -> pixel detector -> FrameMsg), the pixel detector alone on
the same images (``images`` minus it is what the ROS 2 side adds), and a WorkerIntent's CDR.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from swarm.bench import percentiles_us


def _frames(n: int, seed: int) -> list[Any]:
    from sim_bridge.episodes import EpisodeSpec

    world = EpisodeSpec(robots=1, detector="pixels").world()
    out = [world.reset(seed=seed).observations[0]]
    out += [world.step().observations[0] for _ in range(n - 1)]
    return out


def _samples(obs: Any, primary: str) -> list[tuple[str, str, bytes, bytes]]:
    from peer.ros2_input import CAMERA_INFO_TOPIC, DETECTIONS_TOPIC, IMAGE_TOPIC, POSE_TOPIC
    from ros2link import messages as M
    from ros2link import types as T
    from ros2link.attachment import Attachment
    from ros2link.keys import topic_key

    t, cam = obs.t_s, obs.camera
    msgs = [(CAMERA_INFO_TOPIC, T.CAMERA_INFO, M.camera_info_msg(
                t, "c", cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, cam.width_px,
                cam.height_px)),
            (POSE_TOPIC, T.POSE_STAMPED, M.pose_msg(t, *(float(v) for v in obs.pose)))]
    if primary == "images":
        msgs.append((IMAGE_TOPIC, T.IMAGE, M.image_msg(t, "c", obs.image)))
    else:
        msgs.append((DETECTIONS_TOPIC, T.DETECTION2D_ARRAY, M.detections_msg(
            t, "c", obs.classes, obs.boxes_px, obs.confs, obs.tracks)))
    att = Attachment(int(obs.frame) + 1, time.time_ns(), bytes(16)).encode()
    return [(rel, topic_key(0, f"/r1/{rel}", typ), T.serialize(m, typ), att)
            for rel, typ, m in msgs]


def _time_frame(inp: Any, samples: list[tuple[str, str, bytes, bytes]]) -> float:
    t0 = time.perf_counter()
    got = [f for rel, key, payload, att in samples for f in inp.on_sample(rel, key, payload, att)]
    dt = time.perf_counter() - t0
    if len(got) != 1:
        raise RuntimeError(f"ros2 bench: a frame gave {len(got)} frame messages")
    return dt


def measure_ros2_input(args: argparse.Namespace) -> dict[str, Any]:
    from peer.image_detectors import make_image_detector
    from peer.ros2_input import Ros2Input, Ros2InputConfig
    from ros2link import messages as M
    from ros2link import types as T

    obs = _frames(max(3, args.ros2_frames + 2), args.seed)

    def refuse(reason: str, kind: str, detail: str) -> None:
        raise RuntimeError(f"ros2 bench: {reason} {kind} {detail}")

    inputs = {m: Ros2Input(Ros2InputConfig("/r1", input=m), "r1", refuse)
              for m in ("detections", "images")}
    detect = make_image_detector("pixels")
    times: dict[str, list[float]] = {"detections": [], "images": [], "pixel_detect": []}
    # Frame by frame in turn, so that the three see the same load; the first two warm up.
    for i, o in enumerate(obs):
        got = {m: _time_frame(inp, _samples(o, m)) for m, inp in inputs.items()}
        t0 = time.perf_counter()
        detect(o.robot, o.frame, o.t_s, o.pose, o.camera, o.image)
        got["pixel_detect"] = time.perf_counter() - t0
        if i >= 2:
            for k, v in got.items():
                times[k].append(v)
    stages: dict[str, Any] = {k: percentiles_us(v) for k, v in times.items()}
    intent = M.worker_intent_msg(1.0, "r1", 3, 10, 2, "collective-3", ["r1", "r2", "r3"],
                                 np.array([0.1, 0.2, 0.6, 0.1]))
    ser_s = []
    for _ in range(200):
        t0 = time.perf_counter()
        T.serialize(intent, T.WORKER_INTENT)
        ser_s.append(time.perf_counter() - t0)
    stages["intent_cdr"] = percentiles_us(ser_s)
    return {"p50": stages["images"]["p50"], "p99": stages["images"]["p99"], "stages": stages,
            "frames": len(obs) - 2, "image_px": [int(obs[0].camera.width_px),
                                             int(obs[0].camera.height_px)]}


MEASUREMENTS = {"ros2_input_us": measure_ros2_input}
