"""Painter's order of the things on the floor, far to near, exact for disjoint footprints.

Everything in the hall stands on the floor on a convex footprint (furniture, racks, robots, a
worker's body). Seen from one eye, two disjoint convex footprints that share a bearing keep the
same front-to-back order along every ray that crosses both, and a ray in 3D passes over the
floor exactly where its trace crosses the footprints: so whichever footprint a shared ray
enters first is in front, whatever the heights. The order is then a topological sort of these
pairwise facts, farthest first among the free choices. Footprints that overlap (a computer on a
desk, crates on a pallet, a worker in a chair) are stacked: the higher base is drawn later, a
worker after the furniture.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from sim_bridge.render.camera_space import CameraView


@dataclass(frozen=True)
class Footprint:
    """Floor outline (K, 2) of one thing, its base height and whether it is a person."""

    polygon: np.ndarray
    base_m: float
    person: bool = False


def paint_order(items: list[Footprint], view: CameraView, half_fov_rad: float) -> list[int]:
    """Indices of the items to draw, far to near; items behind or beside the view are left out."""
    c, s = view.forward_xy
    margin = half_fov_rad + np.radians(3.0)
    rel = np.stack([it.polygon for it in items]).astype(np.float64) - view.eye[:2]  # (N, 4, 2)
    cam2 = np.stack([rel @ np.array([c, s]), rel @ np.array([s, -c])], axis=-1)
    fwd = cam2[..., 0]
    keep, polys = [], []
    for i in np.flatnonzero(fwd.max(axis=1) >= view.near_m):
        p = cam2[i] if fwd[i].min() >= view.near_m else _clip_front(cam2[i], view.near_m)
        if len(p) >= 3:
            keep.append(int(i))
            polys.append(p)
    if not keep:
        return []
    vmax = max(len(p) for p in polys)
    padded = np.stack([np.vstack([p, np.repeat(p[-1:], vmax - len(p), axis=0)]) for p in polys])
    bearing = np.arctan2(padded[..., 1], padded[..., 0])
    lo_a, hi_a = bearing.min(axis=1), bearing.max(axis=1)
    in_view = (lo_a <= margin) & (hi_a >= -margin)
    keep = [k for k, v in zip(keep, in_view, strict=True) if v]
    padded, lo_a, hi_a = padded[in_view], lo_a[in_view], hi_a[in_view]
    n = len(keep)
    if n == 0:
        return []
    near_a = _nearest(padded)
    ii, jj = np.triu_indices(n, 1)
    shared = (lo_a[ii] < hi_a[jj]) & (lo_a[jj] < hi_a[ii])
    ii, jj = ii[shared], jj[shared]
    theta = 0.5 * (np.maximum(lo_a[ii], lo_a[jj]) + np.minimum(hi_a[ii], hi_a[jj]))
    en_i, ex_i = _ray_hits(padded[ii], theta)
    en_j, ex_j = _ray_hits(padded[jj], theta)
    # before[a] holds the items that must be drawn before a (they are behind it).
    before: list[set[int]] = [set() for _ in range(n)]
    for k in range(len(ii)):
        a, b = int(ii[k]), int(jj[k])
        back = _behind(a, b, en_i[k], ex_i[k], en_j[k], ex_j[k], items[keep[a]],
                       items[keep[b]], near_a)
        if back == a:
            before[b].add(a)
        elif back == b:
            before[a].add(b)
    return [keep[k] for k in _topological(before, near_a)]


def _behind(a: int, b: int, en_a: float, ex_a: float, en_b: float, ex_b: float,
            it_a: Footprint, it_b: Footprint, near: np.ndarray) -> int:
    """Which of a, b is drawn first."""
    if np.isfinite(en_a) and np.isfinite(en_b):
        if ex_a <= en_b + 1e-6:
            return b
        if ex_b <= en_a + 1e-6:
            return a
        # Overlapping footprints: stacked things, lower base first, people last.
        if it_a.person != it_b.person:
            return b if it_a.person else a
        if abs(it_a.base_m - it_b.base_m) > 1e-6:
            return a if it_a.base_m < it_b.base_m else b
        return a if en_a > en_b else b
    return a if near[a] > near[b] else b


def _topological(before: list[set[int]], near: np.ndarray) -> list[int]:
    n = len(before)
    after: list[list[int]] = [[] for _ in range(n)]
    indeg = np.zeros(n, dtype=np.int64)
    for k, deps in enumerate(before):
        indeg[k] = len(deps)
        for d in deps:
            after[d].append(k)
    heap = [(-float(near[k]), k) for k in range(n) if indeg[k] == 0]
    heapq.heapify(heap)
    done = np.zeros(n, dtype=bool)
    order: list[int] = []
    while len(order) < n:
        if not heap:
            # A cycle (three things that overlap each other in turn): break it at the farthest.
            k = int(max(np.flatnonzero(~done), key=lambda i: near[i]))
            indeg[k] = 0
            heap.append((-float(near[k]), k))
        _, k = heapq.heappop(heap)
        if done[k]:
            continue
        done[k] = True
        order.append(k)
        for m in after[k]:
            indeg[m] -= 1
            if indeg[m] == 0 and not done[m]:
                heapq.heappush(heap, (-float(near[m]), m))
    return order


def _clip_front(poly: np.ndarray, near: float) -> np.ndarray:
    """Clip a polygon in (forward, right) coordinates to forward >= near."""
    f = poly[:, 0]
    if np.all(f >= near):
        return poly
    if np.all(f < near):
        return poly[:0]
    out = []
    for k in range(len(poly)):
        a, b = poly[k], poly[(k + 1) % len(poly)]
        if a[0] >= near:
            out.append(a)
        if (a[0] >= near) != (b[0] >= near):
            out.append(a + (near - a[0]) / (b[0] - a[0]) * (b - a))
    return np.asarray(out)


def _nearest(polys: np.ndarray) -> np.ndarray:
    """(N,) distance from the eye (origin) to the boundary of polygons (N, V, 2)."""
    a = polys
    e = np.roll(polys, -1, axis=1) - a
    t = np.clip(-np.sum(a * e, axis=-1) / np.maximum(np.sum(e * e, axis=-1), 1e-12), 0.0, 1.0)
    return np.min(np.linalg.norm(a + t[..., None] * e, axis=-1), axis=1)


def _ray_hits(polys: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Entry and exit distance of rays at bearings theta (P,) through polygons (P, V, 2);
    inf where a ray misses."""
    d = np.stack([np.cos(theta), np.sin(theta)], axis=-1)[:, None, :]      # (P, 1, 2)
    a = polys
    e = np.roll(polys, -1, axis=1) - a
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (a[..., 0] * e[..., 1] - a[..., 1] * e[..., 0]) / denom
        u = (a[..., 0] * d[..., 1] - a[..., 1] * d[..., 0]) / denom
    hit = (np.abs(denom) > 1e-12) & (u >= -1e-9) & (u <= 1 + 1e-9) & (t > 0)
    entry = np.where(hit, t, np.inf).min(axis=1)
    exit_ = np.where(hit, t, -np.inf).max(axis=1)
    return entry, np.where(np.isfinite(entry), exit_, np.inf)
