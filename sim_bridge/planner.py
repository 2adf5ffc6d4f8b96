"""Collision-free paths on an occupancy grid of the floor.

Walkers and robots plan on the same grid (cells of ``cell_m``) with obstacles and station
furniture inflated by their radius. Paths to a station come from a distance field computed once
per station (Dijkstra from its work spot), so a path from anywhere, as after a change of mind,
costs one descent of the field. Paths are then shortened by line-of-sight string pulling.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence

import numpy as np

from sim_bridge import scalar

_STEPS = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
          (-1, -1, 2 ** 0.5), (-1, 1, 2 ** 0.5), (1, -1, 2 ** 0.5), (1, 1, 2 ** 0.5)]


class OccupancyGrid:
    """Free/blocked cells of the floor; index [ix, iy] with x = (ix + 0.5) * cell_m."""

    def __init__(self, floor_m: tuple[float, float], footprints: Sequence[np.ndarray],
                 inflate_m: float, cell_m: float = 0.2) -> None:
        self.cell_m = cell_m
        self.nx = int(np.ceil(floor_m[0] / cell_m))
        self.ny = int(np.ceil(floor_m[1] / cell_m))
        xs = (np.arange(self.nx) + 0.5) * cell_m
        ys = (np.arange(self.ny) + 0.5) * cell_m
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], axis=-1)
        blocked = np.zeros(len(pts), dtype=bool)
        for fp in footprints:
            blocked |= _distance_to_polygon(pts, fp) < inflate_m
        # Keep a margin from the walls of the hall too.
        margin = (pts[:, 0] < inflate_m) | (pts[:, 1] < inflate_m) | \
                 (pts[:, 0] > floor_m[0] - inflate_m) | (pts[:, 1] > floor_m[1] - inflate_m)
        self.blocked = (blocked | margin).reshape(self.nx, self.ny)

    def cell(self, xy: Sequence[float]) -> tuple[int, int]:
        ix = int(scalar.clip(xy[0] / self.cell_m, 0, self.nx - 1))
        iy = int(scalar.clip(xy[1] / self.cell_m, 0, self.ny - 1))
        return ix, iy

    def center(self, c: tuple[int, int]) -> np.ndarray:
        return (np.asarray(c, dtype=np.float64) + 0.5) * self.cell_m

    def is_free(self, xy: Sequence[float]) -> bool:
        ix, iy = int(xy[0] / self.cell_m), int(xy[1] / self.cell_m)
        if not (0 <= ix < self.nx and 0 <= iy < self.ny):
            return False
        return not self.blocked[ix, iy]

    def nearest_free(self, xy: Sequence[float]) -> tuple[int, int]:
        c = self.cell(xy)
        if not self.blocked[c]:
            return c
        free = np.argwhere(~self.blocked)
        d = np.sum((free - np.asarray(c)) ** 2, axis=1)
        return tuple(int(v) for v in free[np.argmin(d)])

    def segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the straight segment a-b crosses no blocked cell."""
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / (self.cell_m * 0.5))) + 1)
        pts = a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]
        ix = np.clip((pts[:, 0] / self.cell_m).astype(int), 0, self.nx - 1)
        iy = np.clip((pts[:, 1] / self.cell_m).astype(int), 0, self.ny - 1)
        return not bool(self.blocked[ix, iy].any())

    def distance_field(self, goal_xy: Sequence[float]) -> np.ndarray:
        """Shortest travel distance (m) from every free cell to the goal (inf if unreachable)."""
        dist = np.full((self.nx, self.ny), np.inf)
        start = self.nearest_free(goal_xy)
        dist[start] = 0.0
        heap = [(0.0, start)]
        blocked = self.blocked
        while heap:
            d, (ix, iy) = heapq.heappop(heap)
            if d > dist[ix, iy]:
                continue
            for dx, dy, w in _STEPS:
                jx, jy = ix + dx, iy + dy
                if 0 <= jx < self.nx and 0 <= jy < self.ny and not blocked[jx, jy]:
                    # No corner cutting between two blocked cells.
                    if dx and dy and (blocked[ix + dx, iy] or blocked[ix, iy + dy]):
                        continue
                    nd = d + w * self.cell_m
                    if nd < dist[jx, jy]:
                        dist[jx, jy] = nd
                        heapq.heappush(heap, (nd, (jx, jy)))
        return dist

    def path_from_field(self, field: np.ndarray, start_xy: Sequence[float],
                        goal_xy: Sequence[float]) -> np.ndarray:
        """(P, 2) smoothed path from start to the field's goal, descending the field."""
        c = self.nearest_free(start_xy)
        if not np.isfinite(field[c]):
            raise ValueError(f"no path from {tuple(start_xy)} to {tuple(goal_xy)}")
        cells = [c]
        while field[c] > 0.0:
            best, best_d = c, field[c]
            for dx, dy, _ in _STEPS:
                jx, jy = c[0] + dx, c[1] + dy
                if 0 <= jx < self.nx and 0 <= jy < self.ny and field[jx, jy] < best_d:
                    best, best_d = (jx, jy), field[jx, jy]
            if best == c:
                break
            c = best
            cells.append(c)
        pts = [np.asarray(start_xy, dtype=np.float64)]
        pts += [self.center(cc) for cc in cells[1:-1]]
        pts.append(np.asarray(goal_xy, dtype=np.float64))
        return self.string_pull(np.array(pts))

    def shortest_path(self, start_xy: Sequence[float], goal_xy: Sequence[float]) -> np.ndarray:
        return self.path_from_field(self.distance_field(goal_xy), start_xy, goal_xy)

    def string_pull(self, pts: np.ndarray) -> np.ndarray:
        """Drop waypoints that a straight free segment can skip."""
        if len(pts) <= 2:
            return pts
        out = [pts[0]]
        i = 0
        while i < len(pts) - 1:
            j = len(pts) - 1
            while j > i + 1 and not self.segment_free(pts[i], pts[j]):
                j -= 1
            out.append(pts[j])
            i = j
        return np.array(out)


def _distance_to_polygon(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance from each point to a convex polygon (0 inside)."""
    n = len(poly)
    d = np.full(len(pts), np.inf)
    inside = np.ones(len(pts), dtype=bool)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        ab = b - a
        ap = pts - a
        t = np.clip(ap @ ab / (ab @ ab), 0.0, 1.0)
        proj = a + t[:, None] * ab
        d = np.minimum(d, np.linalg.norm(pts - proj, axis=1))
        inside &= (ab[0] * ap[:, 1] - ab[1] * ap[:, 0]) >= 0.0
    return np.where(inside, 0.0, d)


def polyline_length(path: np.ndarray) -> np.ndarray:
    """Cumulative arc length at each vertex, starting at 0."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def point_at(path: np.ndarray, cum: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """Point and unit tangent at arc length s along the polyline."""
    s = scalar.clip(s, 0.0, cum[-1])
    i = min(max(int(np.searchsorted(cum, s, side="right")) - 1, 0), len(path) - 2)
    seg = path[i + 1] - path[i]
    L = float(np.linalg.norm(seg))
    tangent = seg / L if L > 1e-9 else np.array([1.0, 0.0])
    frac = 0.0 if L < 1e-9 else (s - cum[i]) / L
    return path[i] + frac * seg, tangent
