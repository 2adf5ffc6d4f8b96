"""Candidate objects in a labelled image and the features a small classifier decides them by.

Pixels that the colour model calls furniture (any object class, or a robot: robots are grey
like desks, and the classifier must learn to say "not an object") form, per label, connected
components. Colour alone cannot tell a desk from a grey robot, a computer from a chair, a
workbench from a pallet, so each component is described by what a detector head would look at:
its label mix, its size and fill, where it sits against the horizon, its size in metres on the
flat floor (bottom row -> range, as ``swarm.geometry`` does), what it stands on, its colour.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sim_bridge.pixels.people import supported
from sim_bridge.render import palette
from swarm.classes import ObjectClass
from swarm.observation import CameraModel

# Labels that start a candidate: the ten object classes, then robots.
CANDIDATE_LABELS = (*(palette.object_label(int(c)) for c in ObjectClass if int(c) > 0),
                    palette.ROBOT)
MIN_AREA_PX = 4
# A candidate narrower or lower than this is too small to classify (YOLO-class detectors lose
# objects below a few pixels as well).
MIN_SIDE_PX = 2
_BACKGROUND = (palette.FLOOR, palette.WALL, palette.CEILING)
_PERSON = (*range(palette.CLOTHING_BASE, palette.NUM_LABELS), palette.SKIN, palette.HAIR)
_KERNEL3 = np.ones((3, 3), np.uint8)
_IS_CANDIDATE = np.zeros(256, bool)
_IS_CANDIDATE[list(CANDIDATE_LABELS)] = True
NUM_FEATURES = 2 * len(CANDIDATE_LABELS) + 14 + 7


@dataclass
class Component:
    label: int
    box: np.ndarray         # (4,) x1, y1, x2, y2 (pixels, inclusive edges)
    area_px: int
    mean_rgb: np.ndarray    # (3,) in [0, 1]
    pixels: tuple[np.ndarray, np.ndarray]   # (ys, xs) of the component


def find_components(labels: np.ndarray, image_bgr: np.ndarray, max_components: int = 48
                    ) -> list[Component]:
    """Connected components of every candidate label, the ``max_components`` largest (a noisy
    image breaks into speckle; a detector keeps a bounded number of proposals).

    One labelling pass over all furniture-coloured pixels (closed, so that noise does not punch
    a surface into pieces) finds the blobs; only a blob that mixes labels is split again per
    label inside its own box: far cheaper than a pass per label over the whole image.
    """
    cand = supported(_IS_CANDIDATE[labels]).view(np.uint8)
    closed = cv2.morphologyEx(cand, cv2.MORPH_CLOSE, _KERNEL3)
    _, cc, stats, _ = cv2.connectedComponentsWithStats(closed, connectivity=8, ltype=cv2.CV_16U)
    blobs = np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] >= MIN_AREA_PX) + 1
    blobs = blobs[np.argsort(-stats[blobs, cv2.CC_STAT_AREA], kind="stable")]
    # (area, label, piece mask over its own box, box x, box y) of every piece, then the largest.
    pieces: list[tuple[int, int, np.ndarray, int, int]] = []
    for b in blobs[:max_components]:
        x, y, w, h = (int(v) for v in stats[b, :4])
        if w < MIN_SIDE_PX or h < MIN_SIDE_PX:
            continue
        inside = (cc[y:y + h, x:x + w] == b) & (cand[y:y + h, x:x + w] > 0)
        lab = labels[y:y + h, x:x + w]
        present, counts = np.unique(lab[inside], return_counts=True)
        keep = counts >= MIN_AREA_PX
        present, counts = present[keep], counts[keep]
        if len(present) == 1:
            m = inside & (lab == present[0])
            pieces.append((int(counts[0]), int(present[0]), m, x, y))
            continue
        for lv in present[np.argsort(-counts)][:8]:
            m = (inside & (lab == lv)).view(np.uint8)
            mc = cv2.morphologyEx(m, cv2.MORPH_CLOSE, _KERNEL3)
            _, sub, st, _ = cv2.connectedComponentsWithStats(mc, connectivity=8,
                                                             ltype=cv2.CV_16U)
            big = np.flatnonzero(st[1:, cv2.CC_STAT_AREA] >= MIN_AREA_PX) + 1
            for c in big[np.argsort(-st[big, cv2.CC_STAT_AREA])][:8]:
                sx, sy, sw, sh = (int(v) for v in st[c, :4])
                pm = (sub[sy:sy + sh, sx:sx + sw] == c) & (m[sy:sy + sh, sx:sx + sw] > 0)
                pieces.append((int(st[c, cv2.CC_STAT_AREA]), int(lv), pm, x + sx, y + sy))
    pieces.sort(key=lambda t: -t[0])
    out = [_component(lv, m, x, y, image_bgr) for _, lv, m, x, y in pieces[:max_components]]
    return [c for c in out if c.area_px >= MIN_AREA_PX]


def _component(label: int, mask: np.ndarray, x0: int, y0: int, image_bgr: np.ndarray
               ) -> Component:
    ys, xs = np.nonzero(mask)
    ys, xs = ys + y0, xs + x0
    rgb = image_bgr[ys, xs, ::-1].mean(axis=0) / 255.0
    box = np.array([xs.min(), ys.min(), xs.max(), ys.max()], np.float64)
    return Component(label, box, len(ys), rgb, (ys, xs))


def component_features(comps: list[Component], labels: np.ndarray, cam: CameraModel,
                       person_boxes: list[np.ndarray]) -> np.ndarray:
    """(C, NUM_FEATURES) float32 description of each component; ``person_boxes`` are the
    workers found in the same image (skin or boots must not become a box or a chair)."""
    H, W = labels.shape
    feats = np.zeros((len(comps), NUM_FEATURES), np.float32)
    nl = len(CANDIDATE_LABELS)
    index = {lab: i for i, lab in enumerate(CANDIDATE_LABELS)}
    for i, c in enumerate(comps):
        x1, y1, x2, y2 = (int(v) for v in c.box)
        w, h = x2 - x1 + 1, y2 - y1 + 1
        f = feats[i]
        f[index[c.label]] = 1.0
        inside = labels[y1:y2 + 1, x1:x2 + 1]
        hist = np.bincount(inside.ravel(), minlength=palette.NUM_LABELS)
        f[nl:2 * nl] = hist[list(CANDIDATE_LABELS)] / inside.size
        k = 2 * nl
        f[k + 0] = np.log1p(c.area_px) / 8.0
        f[k + 1] = np.log1p(w) / 6.0
        f[k + 2] = np.log1p(h) / 6.0
        f[k + 3] = c.area_px / float(w * h)
        f[k + 4] = np.log(h / w) / 2.0
        top = (y1 - cam.cy_px) / cam.fy_px
        bottom = (y2 + 1 - cam.cy_px) / cam.fy_px
        f[k + 5] = top
        f[k + 6] = bottom
        # Size in metres if the component stands on the floor (bottom below the horizon).
        if bottom > 0.01:
            rng = cam.mount_height_m / bottom
            f[k + 7] = 1.0
            f[k + 8] = np.log(rng) / 3.0
            f[k + 9] = w / cam.fx_px * rng
            f[k + 10] = h / cam.fy_px * rng
        f[k + 11] = float(x1 <= 0 or x2 >= W - 1)
        f[k + 12] = float(y1 <= 0 or y2 >= H - 1)
        f[k + 13] = float(c.mean_rgb.mean())
        f[k + 14:k + 17] = c.mean_rgb
        # What lies just below the component: floor, furniture, an obstacle, a person?
        band = labels[min(H - 1, y2 + 1):min(H, y2 + 4), x1:x2 + 1]
        if band.size:
            b = np.bincount(band.ravel(), minlength=palette.NUM_LABELS) / band.size
            f[k + 17] = b[list(_BACKGROUND)].sum()
            f[k + 18] = b[list(CANDIDATE_LABELS)].sum()
            f[k + 19] = b[palette.OBSTACLE] + b[list(_PERSON)].sum()
        else:
            f[k + 17] = -1.0
        f[k + 20] = max((_overlap(c.box, p) for p in person_boxes), default=0.0)
    return feats


def _overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Share of box a inside box b."""
    iw = min(a[2], b[2]) - max(a[0], b[0]) + 1
    ih = min(a[3], b[3]) - max(a[1], b[1]) + 1
    if iw <= 0 or ih <= 0:
        return 0.0
    return float(iw * ih / ((a[2] - a[0] + 1) * (a[3] - a[1] + 1)))
