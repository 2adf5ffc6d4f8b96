"""Line of sight on a floor of box-shaped occluders (2.5-D ray casting).

Every occluder is a footprint polygon with a top height. A ray from the camera to a target point
is blocked by an occluder when it crosses the occluder's footprint below its top. Targets never
block themselves (their own footprint is skipped by owner id).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Occluders:
    """Edges of all occluder footprints: (E, 2, 2) segments, (E,) tops and (E,) owner ids."""

    edges: np.ndarray
    tops_m: np.ndarray
    owners: np.ndarray

    @classmethod
    def from_polygons(cls, polys: list[np.ndarray], tops_m: list[float],
                      owners: list[int]) -> Occluders:
        edges, tops, own = [], [], []
        for poly, top, owner in zip(polys, tops_m, owners, strict=True):
            n = len(poly)
            for i in range(n):
                edges.append((poly[i], poly[(i + 1) % n]))
                tops.append(top)
                own.append(owner)
        if not edges:
            return cls(np.zeros((0, 2, 2)), np.zeros(0), np.zeros(0, dtype=np.int64))
        return cls(np.asarray(edges, dtype=np.float64), np.asarray(tops, dtype=np.float64),
                   np.asarray(own, dtype=np.int64))

    def concat(self, other: Occluders) -> Occluders:
        return Occluders(np.concatenate([self.edges, other.edges]),
                         np.concatenate([self.tops_m, other.tops_m]),
                         np.concatenate([self.owners, other.owners]))


def line_of_sight(eye: np.ndarray, points: np.ndarray, point_owners: np.ndarray,
                  occ: Occluders, exclude_owner: int | None = None) -> np.ndarray:
    """(P,) bool: the straight ray from eye (3,) to each point (P, 3) is unobstructed.

    ``exclude_owner``: the occluders of this owner block nothing (the camera's own robot).
    Only the ray/edge pairs whose crossing lies on the edge (``0 <= u <= 1``, usually a few
    per cent) go on to the height and owner tests; each pair's arithmetic is the same as if
    every test ran on every pair, so the result is too.
    """
    if len(occ.edges) == 0 or len(points) == 0:
        return np.ones(len(points), dtype=bool)
    o = eye[:2]
    d = points[:, :2] - o                          # (P, 2) ray directions (t in [0, 1])
    a = occ.edges[:, 0]                            # (E, 2)
    e = occ.edges[:, 1] - a                        # (E, 2)
    ao = a - o                                     # (E, 2)
    d0, d1 = d[:, 0, None], d[:, 1, None]          # (P, 1)
    # (P, E) arrays, computed in place: the same values as the plain expressions
    # denom = d0 * e1 - d1 * e0 and u = (ao0 * d1 - ao1 * d0) / denom.
    denom = d0 * e[None, :, 1]
    denom -= d1 * e[None, :, 0]
    u = ao[None, :, 0] * d1
    u -= ao[None, :, 1] * d0
    with np.errstate(divide="ignore", invalid="ignore"):
        u /= denom
    on_edge = u >= 0.0
    on_edge &= u <= 1.0
    flat = np.flatnonzero(on_edge)
    pi, ei = np.divmod(flat, denom.shape[1])
    den = denom.ravel()[flat]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ao[:, 0] * e[:, 1] - ao[:, 1] * e[:, 0])[ei] / den
    hit = (np.abs(den) > 1e-12) & (t > 1e-6) & (t < 1.0 - 1e-6)
    ray_z = eye[2] + t * (points[:, 2] - eye[2])[pi]
    hit &= ray_z < occ.tops_m[ei]
    hit &= occ.owners[ei] != point_owners[pi]
    if exclude_owner is not None:
        hit &= occ.owners[ei] != exclude_owner
    blocked = np.zeros(len(points), dtype=bool)
    blocked[pi[hit]] = True
    return ~blocked
