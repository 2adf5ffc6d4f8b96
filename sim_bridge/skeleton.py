"""The 17 COCO keypoints of a worker in 3D, from posture, gait and heading.

Proportions are fractions of the worker's height (anthropometric averages). Postures carry the
station's work: sitting at a desk, bending over crates, reaching onto a bench or a machine
panel; walking swings arms and legs with the gait phase. The head turns on its own yaw: people
look where they are going before their body turns.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from swarm.classes import NUM_KEYPOINTS


class Posture(Enum):
    STAND = "stand"
    WALK = "walk"
    SIT = "sit"
    BEND = "bend"
    REACH = "reach"
    REACH_HIGH = "reach_high"


# (forward, left, up) of each keypoint for a standing person of height 1, arms hanging.
_STAND = np.array([
    [0.090, 0.000, 0.935],   # nose
    [0.070, 0.032, 0.950],   # left eye
    [0.070, -0.032, 0.950],  # right eye
    [0.000, 0.075, 0.935],   # left ear
    [0.000, -0.075, 0.935],  # right ear
    [0.000, 0.120, 0.815],   # left shoulder
    [0.000, -0.120, 0.815],  # right shoulder
    [0.000, 0.135, 0.630],   # left elbow
    [0.000, -0.135, 0.630],  # right elbow
    [0.010, 0.135, 0.485],   # left wrist
    [0.010, -0.135, 0.485],  # right wrist
    [0.000, 0.060, 0.520],   # left hip
    [0.000, -0.060, 0.520],  # right hip
    [0.010, 0.060, 0.285],   # left knee
    [0.010, -0.060, 0.285],  # right knee
    [0.000, 0.060, 0.040],   # left ankle
    [0.000, -0.060, 0.040],  # right ankle
])
assert _STAND.shape == (NUM_KEYPOINTS, 3)
HEAD = slice(0, 5)
LEFT = np.array([1, 3, 5, 7, 9, 11, 13, 15])
RIGHT = np.array([2, 4, 6, 8, 10, 12, 14, 16])
HEAD_CENTRE = np.array([0.0, 0.0, 0.935])


def body_keypoints(posture: Posture, phase_rad: float, speed_mps: float,
                   work_phase_rad: float) -> np.ndarray:
    """(17, 3) keypoints in the body frame for a person of height 1 (head not yet turned)."""
    k = _STAND.copy()
    if posture is Posture.WALK:
        amp_leg = 0.12 * min(1.0, speed_mps / 1.3)
        amp_arm = 0.06 * min(1.0, speed_mps / 1.3)
        sw = np.sin(phase_rad)
        k[13, 0] += amp_leg * sw          # left knee forward when left leg swings
        k[15, 0] += 1.8 * amp_leg * sw
        k[14, 0] -= amp_leg * sw
        k[16, 0] -= 1.8 * amp_leg * sw
        k[7, 0] -= amp_arm * sw           # arms swing opposite to legs
        k[9, 0] -= 1.7 * amp_arm * sw
        k[8, 0] += amp_arm * sw
        k[10, 0] += 1.7 * amp_arm * sw
        k[:, 2] += 0.008 * np.abs(np.cos(phase_rad))  # bob
    elif posture is Posture.SIT:
        drop = 0.25
        k[:13, 2] -= drop
        k[11:13, 0] -= 0.05
        k[13:15] = [[0.22, 0.07, 0.27], [0.22, -0.07, 0.27]]
        k[15:17] = [[0.25, 0.07, 0.04], [0.25, -0.07, 0.04]]
        k[7:9, 0] += 0.10
        k[9:11] = [[0.24, 0.10, 0.42], [0.24, -0.10, 0.42]]
        k[9:11, 0] += 0.02 * np.sin(work_phase_rad * 3.0)  # typing
    elif posture is Posture.BEND:
        depth = 0.5 + 0.5 * np.sin(work_phase_rad)       # bend and rise again
        pitch = np.radians(55.0) * depth
        upper = np.arange(11)
        hip_z = 0.52 - 0.06 * depth
        rel = k[upper] - np.array([0.0, 0.0, 0.52])
        c, s = np.cos(pitch), np.sin(pitch)
        k[upper, 0] = rel[:, 0] * c + rel[:, 2] * s
        k[upper, 2] = hip_z - rel[:, 0] * s + rel[:, 2] * c
        k[11:13, 2] = hip_z
        k[13:15, 0] += 0.06 * depth
        k[13:15, 2] -= 0.04 * depth
        k[9:11, 0] += 0.08 * depth
        k[9:11, 2] -= 0.10 * depth
    elif posture in (Posture.REACH, Posture.REACH_HIGH):
        lift = 0.14 if posture is Posture.REACH_HIGH else 0.0
        k[7:9, 0] += 0.14
        k[7:9, 2] += 0.05 + lift * 0.5
        k[9:11, 0] += 0.28
        k[9:11, 2] += 0.15 + lift
        k[9, 0] += 0.03 * np.sin(work_phase_rad * 2.0)
        k[10, 0] -= 0.03 * np.sin(work_phase_rad * 2.0)
    return k


def world_keypoints(xy: np.ndarray, body_yaw: float, head_yaw: float, height_m: float,
                    posture: Posture, phase_rad: float, speed_mps: float,
                    work_phase_rad: float) -> np.ndarray:
    """(17, 3) keypoints in the world (metres)."""
    k = body_keypoints(posture, phase_rad, speed_mps, work_phase_rad) * height_m
    # The head turns about its centre by the head's yaw relative to the body.
    centre = k[HEAD].mean(axis=0)
    rel = head_yaw - body_yaw
    c, s = np.cos(rel), np.sin(rel)
    h = k[HEAD] - centre
    k[HEAD, 0] = centre[0] + h[:, 0] * c - h[:, 1] * s
    k[HEAD, 1] = centre[1] + h[:, 0] * s + h[:, 1] * c
    c, s = np.cos(body_yaw), np.sin(body_yaw)
    out = np.empty_like(k)
    out[:, 0] = xy[0] + k[:, 0] * c - k[:, 1] * s
    out[:, 1] = xy[1] + k[:, 0] * s + k[:, 1] * c
    out[:, 2] = k[:, 2]
    return out
