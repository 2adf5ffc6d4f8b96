"""A tiny synthetic factory for tests: static robots, humans walking between four stations.

It renders detections with the same flat-floor pinhole model swarm.geometry inverts, so tests
can check geometry and run the whole pipeline on Episodes without the real simulator.
"""

from __future__ import annotations

import json

import numpy as np

from swarm.classes import NUM_KEYPOINTS, ObjectClass
from swarm.data.episode import FORMAT_VERSION, Episode
from swarm.observation import CameraModel

STATIONS = np.array([[3.0, 3.0], [17.0, 3.0], [12.0, 11.0], [15.0, 11.5]])
OBJECTS = [  # (class, station, dx, dy, width_m, height_m)
    (ObjectClass.CRATE, 0, -1.0, 0.5, 0.6, 0.6), (ObjectClass.BOX, 0, 0.8, 0.8, 0.4, 0.4),
    (ObjectClass.PALLET, 0, 0.0, 1.2, 1.2, 0.15),
    (ObjectClass.DESK, 1, 0.0, 1.0, 1.4, 0.75), (ObjectClass.CHAIR, 1, 0.0, 0.5, 0.5, 0.9),
    (ObjectClass.DRAWER, 1, 1.0, 1.0, 0.5, 0.7), (ObjectClass.COMPUTER, 1, -0.4, 1.1, 0.4, 0.45),
    (ObjectClass.WORKBENCH, 2, 0.0, -1.0, 1.6, 0.9), (ObjectClass.CHAIR, 2, 0.5, -0.5, 0.5, 0.9),
    (ObjectClass.CNC_MACHINE, 3, 0.5, 1.2, 1.5, 1.8), (ObjectClass.TABLE, 3, -0.8, 1.0, 1.0, 0.75),
]
CAMERA = CameraModel(400.0, 400.0, 320.0, 240.0, 640, 480, 1.0, 14.0)
ROBOT_POSES = np.array([[1.0, 7.0, 0.0], [10.0, 0.5, np.pi / 2], [19.0, 7.0, np.pi],
                        [10.0, 13.5, -np.pi / 2], [1.0, 13.0, -0.6], [19.0, 1.0, 2.5]])
HUMAN_COLORS = np.array([[0.9, 0.9, 0.1], [0.9, 0.1, 0.1], [0.1, 0.2, 0.9]])


def project(xy: np.ndarray, pose: np.ndarray, cam: CameraModel, width_m: float,
            height_m: float) -> np.ndarray | None:
    """Box (4,) of an upright object of given size at world xy, None if not visible."""
    dx, dy = xy[0] - pose[0], xy[1] - pose[1]
    c, s = np.cos(pose[2]), np.sin(pose[2])
    fwd, left = c * dx + s * dy, -s * dx + c * dy
    if fwd < 0.5 or np.hypot(fwd, left) > cam.range_m:
        return None
    u = cam.cx_px - cam.fx_px * left / fwd
    half = 0.5 * cam.fx_px * width_m / fwd
    v2 = cam.cy_px + cam.fy_px * cam.mount_height_m / fwd
    v1 = cam.cy_px + cam.fy_px * (cam.mount_height_m - height_m) / fwd
    if u + half < 0 or u - half > cam.width_px or v2 > cam.height_px:
        return None
    return np.array([max(u - half, 0.0), v1, min(u + half, cam.width_px), v2], np.float32)


def _walk(rng: np.random.Generator, T: int, fps: float) -> tuple[np.ndarray, np.ndarray,
                                                                 np.ndarray]:
    pos = np.zeros((T, 2), np.float32)
    label = np.zeros(T, np.int8)
    walking = np.zeros(T, bool)
    cur = int(rng.integers(4))
    p = STATIONS[cur].copy()
    t = 0
    while t < T:
        dwell = int(rng.integers(10, 30))
        for _ in range(dwell):
            if t >= T:
                break
            pos[t], label[t] = p, cur
            t += 1
        nxt = int(rng.choice([a for a in range(4) if a != cur]))
        goal = STATIONS[nxt]
        speed = 1.3 / fps
        while t < T and np.linalg.norm(goal - p) > speed:
            p = p + speed * (goal - p) / np.linalg.norm(goal - p)
            pos[t], label[t], walking[t] = p, nxt, True
            t += 1
        p, cur = goal.copy(), nxt
    return pos, label, walking


def make_episode(seed: int = 0, robots: int = 3, frames: int = 80, humans: int = 1,
                 scenario: int = 1) -> Episode:
    rng = np.random.default_rng(seed)
    fps = 10.0
    R, T, H = robots, frames, humans
    walks = [_walk(rng, T, fps) for _ in range(H)]
    truth_pos = np.stack([w[0] for w in walks], axis=1)
    truth_label = np.stack([w[1] for w in walks], axis=1)
    truth_walk = np.stack([w[2] for w in walks], axis=1)
    pose = np.repeat(ROBOT_POSES[:R, None, :], T, axis=1).astype(np.float32)
    rf, cls, box, conf, track, color = [], [], [], [], [], []
    kp = np.zeros((R, T, H, NUM_KEYPOINTS, 3), np.float32)
    kp_seen = np.zeros((R, T, H), bool)
    vis = np.zeros((R, T), np.float32)
    n_total = len(OBJECTS) + H
    for r in range(R):
        for t in range(T):
            n_seen = 0
            for h in range(H):
                b = project(truth_pos[t, h], pose[r, t], CAMERA, 0.5, 1.75)
                if b is None or rng.random() < 0.1:
                    continue
                rf.append((r, t))
                cls.append(0)
                box.append(b + rng.normal(0, 1.0, 4).astype(np.float32))
                conf.append(0.85 + 0.1 * rng.random())
                track.append(h + 1)
                color.append(HUMAN_COLORS[h % 3])
                n_seen += 1
                bw, bh = b[2] - b[0], b[3] - b[1]
                base = np.linspace(0, 1, NUM_KEYPOINTS)
                kp[r, t, h, :, 0] = b[0] + bw * (0.5 + 0.3 * np.sin(7 * base + t * 0.3))
                kp[r, t, h, :, 1] = b[1] + bh * base
                kp[r, t, h, :, 2] = 0.9
                kp_seen[r, t, h] = True
            for c, st, dx, dy, w, hh in OBJECTS:
                b = project(STATIONS[st] + [dx, dy], pose[r, t], CAMERA, w, hh)
                if b is None:
                    continue
                rf.append((r, t))
                cls.append(int(c))
                box.append(b)
                conf.append(0.9)
                track.append(-1)
                color.append([0.5, 0.4, 0.3])
                n_seen += 1
            vis[r, t] = n_seen / n_total
    meta = {"scenario": scenario, "layout": "synthetic", "seed": seed, "fps": fps,
            "robots": [f"r{i + 1}" for i in range(R)], "humans": list(range(1, H + 1)),
            "stations": STATIONS.tolist(), "floor_m": [20.0, 14.0], "format": FORMAT_VERSION}
    json.dumps(meta)
    n = len(cls)
    return Episode(
        meta=meta, pose=pose, camera=np.tile(CAMERA.as_array(), (R, 1)), visibility=vis,
        det_rf=np.array(rf, np.int32).reshape(n, 2), det_cls=np.array(cls, np.int16),
        det_box=np.array(box, np.float32).reshape(n, 4), det_conf=np.array(conf, np.float32),
        det_track=np.array(track, np.int16), det_color=np.array(color, np.float32).reshape(n, 3),
        kp=kp, kp_seen=kp_seen, truth_pos=truth_pos, truth_label=truth_label,
        truth_walking=truth_walk,
    )
