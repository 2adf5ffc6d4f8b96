"""A worker drawn as an articulated figure driven by the 17 COCO joints of ``HumanState``.

The coverall (torso, arms, legs) is in the worker's clothing colour: a tapered box from the hips
to the shoulders and thick segments for the limbs. The head is a sphere with hair at the back,
so the face shows only when the worker faces the camera; hands and neck are skin, boots a dark
shade of the coverall.
Parts are drawn far to near; the head wins ties with the torso (it sits on top of it).
Widths are fractions of the worker's height, like the joints in ``sim_bridge.skeleton``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sim_bridge.humans import HumanState
from sim_bridge.render import palette
from sim_bridge.render.canvas import Canvas
from sim_bridge.render.lighting import Lighting
from sim_bridge.render.solids import draw_box

# (joint a, joint b, width as a share of height): upper arms, forearms, thighs, shins.
_LIMBS = ((5, 7, 0.052), (7, 9, 0.042), (6, 8, 0.052), (8, 10, 0.042),
          (11, 13, 0.085), (13, 15, 0.065), (12, 14, 0.085), (14, 16, 0.065))
HEAD_RADIUS = 0.068
HAND_RADIUS = 0.028
NECK_WIDTH = 0.06
SHOE_LENGTH = 0.075
SHOE_WIDTH = 0.05
# Torso half-widths (across, front-back) at the hips and the shoulders.
_HIP_HALF = (0.095, 0.06)
_SHOULDER_HALF = (0.13, 0.065)


def draw_figure(canvas: Canvas, h: HumanState, light: Lighting) -> None:
    """Draw one worker (far parts first)."""
    H = h.height_m
    kp = np.asarray(h.keypoints, dtype=np.float64)
    view = canvas.view
    # What the worker wears (one colour for all in a same-clothes world), not their id.
    cloth = palette.CLOTHING_RGB[h.clothing_index]
    cloth_label = palette.clothing_label(h.clothing_index + 1)
    to_cam = view.eye[:2] - h.xy
    to_cam /= max(1e-9, float(np.linalg.norm(to_cam)))
    # Limbs are round: shade them as a surface turned half towards the camera.
    limb_shade = float(light.shade(np.array([[to_cam[0] * 0.7, to_cam[1] * 0.7, 0.7]]))[0])
    fwd = np.array([np.cos(h.body_yaw), np.sin(h.body_yaw), 0.0])
    parts: list[tuple[float, Callable[[], None]]] = []

    def depth(*pts: np.ndarray) -> float:
        return float(np.mean(view.to_cam(np.stack(pts))[:, 2]))

    for a, b, w in _LIMBS:
        pa, pb = view.to_cam(kp[[a, b]])
        parts.append((depth(kp[a], kp[b]), _seg(canvas, pa, pb, w * H, light.bgr(
            cloth, limb_shade * 0.95), cloth_label)))
    for ankle in (15, 16):
        toe = kp[ankle] + fwd * SHOE_LENGTH * H
        toe[2] = kp[ankle, 2] * 0.6
        pa, pb = view.to_cam(np.stack([kp[ankle], toe]))
        parts.append((depth(kp[ankle], toe), _seg(canvas, pa, pb, SHOE_WIDTH * H, light.bgr(
            cloth, limb_shade * palette.BOOT_SHADE), cloth_label)))
    for wrist in (9, 10):
        c = view.to_cam(kp[wrist][None])[0]
        parts.append((float(c[2]) - 0.01, _disc(canvas, c, HAND_RADIUS * H, light.bgr(
            palette.SKIN_RGB, limb_shade), palette.SKIN)))
    torso = _torso_corners(kp, H)
    torso_depth = depth(*torso)
    parts.append((torso_depth, lambda: draw_box(canvas, torso, cloth, light, cloth_label)))
    head_c = kp[3:5].mean(axis=0)
    neck_a, neck_b = view.to_cam(np.stack([kp[5:7].mean(axis=0), head_c]))
    parts.append((torso_depth - 0.001, _seg(canvas, neck_a, neck_b, NECK_WIDTH * H, light.bgr(
        palette.SKIN_RGB, limb_shade * 0.85), palette.SKIN)))
    face_dir = kp[0] - head_c
    face_dir[2] = 0.0
    face_dir /= max(1e-9, float(np.linalg.norm(face_dir)))
    parts.append((min(torso_depth, depth(head_c)) - 0.002,
                  lambda: _head(canvas, head_c, face_dir, HEAD_RADIUS * H, light, limb_shade)))
    for _, draw in sorted(parts, key=lambda p: -p[0]):
        draw()


def _seg(canvas: Canvas, a: np.ndarray, b: np.ndarray, width_m: float,
         bgr: tuple[float, float, float], label: int) -> Callable[[], None]:
    return lambda: canvas.segment(a, b, width_m, bgr, label)


def _disc(canvas: Canvas, c: np.ndarray, r: float, bgr: tuple[float, float, float],
          label: int) -> Callable[[], None]:
    return lambda: canvas.disc(c, r, bgr, label)


def _head(canvas: Canvas, centre: np.ndarray, face_dir: np.ndarray, r: float, light: Lighting,
          shade: float) -> None:
    """Hair-covered sphere with the face on the side the nose points to."""
    view = canvas.view
    c = view.to_cam(centre[None])[0]
    canvas.disc(c, r, light.bgr(palette.HAIR_RGB, shade), palette.HAIR)
    # Where the face's centre sits, seen from the camera: in front of the head when the worker
    # looks at the camera, hidden behind it when they look away.
    face_c = centre + face_dir * 0.45 * r - np.array([0.0, 0.0, 0.2 * r])
    fc = view.to_cam(face_c[None])[0]
    if fc[2] < c[2]:
        canvas.disc(fc, 0.68 * r, light.bgr(palette.SKIN_RGB, shade), palette.SKIN)


def _torso_corners(kp: np.ndarray, H: float) -> np.ndarray:
    """(8, 3) tapered box from the hips (bottom) to just above the shoulders (top)."""
    hip_c = kp[11:13].mean(axis=0)
    sh_c = kp[5:7].mean(axis=0)
    up = sh_c - hip_c
    up /= max(1e-9, float(np.linalg.norm(up)))
    across = kp[5] - kp[6]
    across -= (across @ up) * up
    across /= max(1e-9, float(np.linalg.norm(across)))
    front = np.cross(across, up)
    top_c = sh_c + up * 0.02 * H

    def ring(c: np.ndarray, half: tuple[float, float]) -> np.ndarray:
        a, f = across * half[0] * H, front * half[1] * H
        return np.stack([c - a - f, c + a - f, c + a + f, c - a + f])

    return np.vstack([ring(hip_c, _HIP_HALF), ring(top_c, _SHOULDER_HALF)])
