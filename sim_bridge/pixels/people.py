"""Finding workers in a labelled image: one figure per clothing colour.

A worker's coverall is the most saturated colour in the hall and each worker wears their own
colour, so the pixels of one clothing label, closed over small gaps, give the figure; the
largest blob is the body, nearby blobs of the same colour are limbs cut off by an occluder.
Skin and hair pixels next to the body are added (head, hands). What comes out is the figure's
mask and box, and the features a small verifier (``nets.mlp``) tells a worker from a cloud of
coloured noise by: how dense and upright the blob is, whether it has a head, how tall it is on
the floor, what else is in its box, how much its colour varies.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sim_bridge.pixels.colour_model import UNKNOWN
from sim_bridge.render import palette
from swarm.observation import CameraModel

# A figure smaller than this is not reported (a real detector needs a few pixels too).
MIN_AREA_PX = 10
MIN_HEIGHT_PX = 5
_KERNEL3 = np.ones((3, 3), np.uint8)
NUM_PERSON_FEATURES = 22


@dataclass
class PersonBlob:
    human_id: int
    box: np.ndarray            # (4,) x1, y1, x2, y2 (pixels, inclusive edges)
    mask: np.ndarray           # (h, w) bool over the box
    area_px: int
    cloth_px: int
    head_px: int
    pieces: int


def find_people(labels: np.ndarray) -> list[PersonBlob]:
    """Every clothing colour that forms a figure-sized blob, largest blob per colour."""
    present = np.bincount(labels.ravel(), minlength=256)
    attach = (labels == palette.SKIN) | (labels == palette.HAIR)
    out = []
    for k in range(len(palette.CLOTHING_RGB)):
        lab = palette.CLOTHING_BASE + k
        if present[lab] < MIN_AREA_PX:
            continue
        blob = _figure(labels == lab, attach, k + 1)
        if blob is not None:
            out.append(blob)
    return out


def supported(mask: np.ndarray, min_neighbours: int = 2) -> np.ndarray:
    """Pixels of ``mask`` with at least ``min_neighbours`` of their 8 neighbours in it: drops
    isolated speckle, keeps 1-pixel-thin limbs (a line has two neighbours)."""
    m = mask.view(np.uint8) if mask.dtype == bool else mask
    n = cv2.boxFilter(m, cv2.CV_16S, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
    return mask & (n - m >= min_neighbours)


def _figure(cloth: np.ndarray, attach: np.ndarray, human_id: int) -> PersonBlob | None:
    H, W = cloth.shape
    cloth = supported(cloth)
    closed = cv2.morphologyEx(cloth.view(np.uint8), cv2.MORPH_CLOSE, _KERNEL3)
    n, cc, stats, _ = cv2.connectedComponentsWithStats(closed, connectivity=8,
                                                       ltype=cv2.CV_16U)
    if n <= 1:
        return None
    main = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[main, cv2.CC_STAT_AREA] < MIN_AREA_PX:
        return None
    x, y, w, h = (int(v) for v in stats[main, :4])
    # Other blobs of the same colour within reach of the body belong to it (an arm or the legs
    # seen past an occluder).
    rx, ry = max(3, w // 2), max(3, h // 3)
    s = stats[1:]
    near = (s[:, 4] >= 3) & (s[:, 0] <= x + w + rx) & (s[:, 0] + s[:, 2] >= x - rx) & \
        (s[:, 1] <= y + h + 2 * ry) & (s[:, 1] + s[:, 3] >= y - ry)
    keep = np.flatnonzero(near) + 1
    sel = s[keep - 1]
    x1, y1 = int(sel[:, 0].min()), int(sel[:, 1].min())
    x2, y2 = int((sel[:, 0] + sel[:, 2]).max()) - 1, int((sel[:, 1] + sel[:, 3]).max()) - 1
    bh = y2 - y1 + 1
    # Head above, hands beside: skin and hair pixels touching the body's neighbourhood.
    ax1, ax2 = max(0, x1 - bh // 4 - 1), min(W - 1, x2 + bh // 4 + 1)
    ay1, ay2 = max(0, y1 - bh // 3 - 2), min(H - 1, y2 + bh // 8 + 2)
    body = np.isin(cc[ay1:ay2 + 1, ax1:ax2 + 1], keep)
    region = attach[ay1:ay2 + 1, ax1:ax2 + 1]
    near_body = cv2.dilate(body.view(np.uint8), np.ones((5, 5), np.uint8),
                           iterations=max(1, bh // 20)) > 0
    extra = region & _connected_to(region, near_body)
    full = body | extra
    ys, xs = np.nonzero(full)
    bx1, bx2 = ax1 + int(xs.min()), ax1 + int(xs.max())
    by1, by2 = ay1 + int(ys.min()), ay1 + int(ys.max())
    if by2 - by1 + 1 < MIN_HEIGHT_PX:
        return None
    mask = full[by1 - ay1:by2 - ay1 + 1, bx1 - ax1:bx2 - ax1 + 1]
    head = int(extra[: max(1, (y1 - ay1) + bh // 4)].sum())
    return PersonBlob(human_id, np.array([bx1, by1, bx2, by2], np.float64), mask,
                      int(mask.sum()), int(body.sum()), head, len(keep))


def person_features(p: PersonBlob, labels: np.ndarray, gray: np.ndarray, cam: CameraModel
                    ) -> np.ndarray:
    """(NUM_PERSON_FEATURES,) float32 description of one candidate figure."""
    x1, y1, x2, y2 = (int(v) for v in p.box)
    h, w = y2 - y1 + 1, x2 - x1 + 1
    box_lab = labels[y1:y2 + 1, x1:x2 + 1]
    hist = np.bincount(box_lab.ravel(), minlength=256) / box_lab.size
    f = np.zeros(NUM_PERSON_FEATURES, np.float32)
    f[0] = np.log1p(p.area_px) / 8.0
    f[1] = np.log1p(h) / 6.0
    f[2] = np.log1p(w) / 6.0
    f[3] = p.area_px / float(h * w)
    f[4] = p.cloth_px / max(1, p.area_px)
    f[5] = min(1.0, p.head_px / max(1.0, 0.1 * p.area_px))
    f[6] = np.log(h / w) / 2.0
    top = (y1 - cam.cy_px) / cam.fy_px
    bottom = (y2 + 1 - cam.cy_px) / cam.fy_px
    f[7], f[8] = top, bottom
    if bottom > 0.01:
        rng = cam.mount_height_m / bottom
        f[9] = 1.0
        f[10] = np.log(rng) / 3.0
        f[11] = h / cam.fy_px * rng / 1.75
        f[12] = w / cam.fx_px * rng
    f[13] = hist[UNKNOWN]
    f[14] = hist[[palette.FLOOR, palette.WALL, palette.CEILING, palette.OBSTACLE]].sum()
    f[15] = hist[palette.OBJECT_BASE + 1:palette.OBJECT_BASE + 11].sum() + hist[palette.ROBOT]
    ys, xs = np.nonzero(p.mask)
    g = gray[ys + y1, xs + x1].astype(np.float32)
    f[16] = float(g.mean()) / 255.0
    f[17] = float(g.std()) / 64.0
    # Roughness of the outline: a body has a short boundary for its area, speckle a long one.
    edge = p.mask & ~cv2.erode(p.mask.view(np.uint8), _KERNEL3, borderType=cv2.BORDER_CONSTANT,
                               borderValue=0).astype(bool)
    f[18] = float(edge.sum()) / max(1.0, float(p.area_px))
    f[19] = min(p.pieces, 10) / 5.0
    f[20] = float(x1 <= 0 or x2 >= labels.shape[1] - 1)
    f[21] = float(y2 >= labels.shape[0] - 1)
    return f


def _connected_to(region: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """Pixels of ``region`` in connected components that meet ``seed``."""
    if not region.any():
        return region
    _, cc = cv2.connectedComponents(region.view(np.uint8), connectivity=8)
    hit = np.unique(cc[seed & region])
    hit = hit[hit > 0]
    return np.isin(cc, hit)
