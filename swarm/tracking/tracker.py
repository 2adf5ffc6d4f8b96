r"""One robot's multi-person tracker: a constant-velocity Kalman filter per track.

State :math:`s = (x, y, v_x, v_y)` in the world frame (m, m/s). Per frame of
:math:`\Delta t` = 0.1 s, prediction with a white-acceleration model of spectral density
:math:`q` (workers turn and stop):

.. math::
    F = \begin{bmatrix} I & \Delta t\,I \\ 0 & I \end{bmatrix}, \qquad
    Q = q \begin{bmatrix} \Delta t^3/3\,I & \Delta t^2/2\,I \\ \Delta t^2/2\,I & \Delta t\,I
    \end{bmatrix},

then each detection :math:`z` (a :class:`~swarm.tracking.measure.PersonMeasurement`: a
position whose covariance :math:`R` is elongated along the viewing ray) is scored against each
track by the Mahalanobis distance of its innovation,
:math:`d^2 = (z - Hs)^\top S^{-1} (z - Hs)` with :math:`S = HPH^\top + R`, plus the log-det
of :math:`S` and an appearance term :math:`\lVert a_z - a_t\rVert^2 / \sigma_a^2`. Pairs
beyond either gate are impossible; the rest are assigned by
``scipy.optimize.linear_sum_assignment``. An unmatched detection starts a track; a track
unmatched for more than ``max_gap_s`` (occlusion) ends.

Track ids are this robot's own (1, 2, ...): they mean nothing to other robots;
:mod:`swarm.tracking.fleet` names them fleet-wide.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from swarm.tracking.measure import PersonMeasurement, Point

# Gate on the squared Mahalanobis distance (2 degrees of freedom). A Gaussian's 99.9 % would be
# 13.8, but floor placement has heavy tails (a worker's feet hidden behind a bench put the box
# bottom, and so the range, metres off): 30 kept IDF1 0.99 where 13.8 gave 0.90 on the
# development recordings of docs/association.md.
GATE_CHI2 = 30.0
# Cost of a forbidden pair in the assignment matrix (never chosen while any finite one fits).
FORBIDDEN = 1e6


@dataclass
class TrackerConfig:
    dt_s: float = 0.1
    # White-acceleration density (m^2/s^3): a worker changes speed by ~1 m/s within a second.
    accel_density: float = 2.0
    # How long a track coasts unseen (occlusion by a rack, a robot, another worker).
    max_gap_s: float = 2.0
    gate_chi2: float = GATE_CHI2
    # Appearance: mean-RGB distance scale and gate (the detector's colour noise is ~0.05 per
    # channel, so one worker's boxes stay within ~0.2 of each other).
    app_sigma: float = 0.1
    app_gate: float = 0.35
    # Weight of the appearance memory's update per matched detection.
    app_alpha: float = 0.2
    # Initial velocity uncertainty of a new track (m/s): a worker may be walking at 1.5 m/s.
    init_speed_std: float = 1.0

    def __post_init__(self) -> None:
        if self.dt_s <= 0 or self.max_gap_s < 0 or self.gate_chi2 <= 0:
            raise ValueError("dt_s and gate_chi2 must be positive, max_gap_s >= 0")
        if not 0 < self.app_alpha <= 1 or self.app_sigma <= 0 or self.app_gate <= 0:
            raise ValueError("app_alpha in (0, 1], app_sigma and app_gate positive")


@dataclass
class Track:
    """One tracked person: id, Kalman state (4,) and covariance (4, 4), appearance (3,)."""

    id: int
    s: np.ndarray
    P: np.ndarray
    app: np.ndarray
    born: int
    last: int  # last frame with a detection
    hits: int = 1
    row: int = -1  # detection row matched this frame (-1: coasting)
    local: int = -1  # that detection's frame-local id
    meas: PersonMeasurement | None = field(default=None, repr=False)
    # Frames between its latest detection and the one before (1: seen in consecutive frames;
    # 0: born this frame). A track found again after coasting may have taken another worker.
    gap_frames: int = 0

    @property
    def xy(self) -> np.ndarray:
        return self.s[:2]

    @property
    def vel(self) -> np.ndarray:
        return self.s[2:]

    @property
    def pos_std_m(self) -> float:
        """Standard deviation of the position estimate (m, the larger axis)."""
        return float(np.sqrt(max(self.P[0, 0], self.P[1, 1])))


def mahalanobis2(dx: float, dy: float, sxx: float, sxy: float, syy: float
                 ) -> tuple[float, float]:
    """Squared Mahalanobis distance of (dx, dy) under [[sxx, sxy], [sxy, syy]], and the
    covariance's log-determinant."""
    det = sxx * syy - sxy * sxy
    return (dx * dx * syy - 2.0 * dx * dy * sxy + dy * dy * sxx) / det, math.log(det)


def assign(c: np.ndarray) -> list[tuple[int, int]]:
    """The (row, column) pairs of the cheapest assignment of cost matrix ``c``, pairs at
    FORBIDDEN or above left out."""
    if c.size == 0:
        return []
    if 1 in c.shape:  # one track or one detection: the assignment is the cheapest pair
        flat = c.ravel().tolist()
        k = min(range(len(flat)), key=flat.__getitem__)  # the first of equal minima
        if flat[k] >= FORBIDDEN:
            return []
        return [(k, 0)] if c.shape[1] == 1 else [(0, k)]
    rows, cols = linear_sum_assignment(c)
    return [(int(r), int(k)) for r, k in zip(rows, cols, strict=True) if c[r, k] < FORBIDDEN]


class PersonTracker:
    """Tracks the persons of one robot's frames (see the module docstring)."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.cfg = config or TrackerConfig()
        dt, q = self.cfg.dt_s, self.cfg.accel_density
        eye = np.eye(2)
        self._F = np.block([[eye, dt * eye], [np.zeros((2, 2)), eye]])
        self._Q = q * np.block([[dt ** 3 / 3 * eye, dt ** 2 / 2 * eye],
                                [dt ** 2 / 2 * eye, dt * eye]])
        self.tracks: list[Track] = []
        self._next_id = 1
        self._frame: int | None = None

    def reset(self) -> None:
        self.tracks.clear()
        self._next_id = 1
        self._frame = None

    def update(self, frame: int, meas: list[PersonMeasurement]) -> list[Track]:
        """Advance to ``frame`` and take its detections; returns the tracks matched this frame
        (one per detection, in detection order)."""
        self.predict(frame)
        for t in self.tracks:
            t.row, t.local, t.meas = -1, -1, None
        matched = self.take(frame, meas)
        for m, t in zip(meas, matched, strict=True):
            t.row, t.local, t.meas = m.row, m.local, m
        self.prune(frame)
        return matched

    def predict(self, frame: int,
                known: Mapping[int, tuple[np.ndarray, np.ndarray]] | None = None) -> None:
        """Every track's state predicted on to ``frame`` (one step at least). ``known``: track
        id -> (state, covariance) already predicted to ``frame`` from the current ones (the
        fleet replica predicts its tracks a frame ahead to name the own detections)."""
        steps = 1 if self._frame is None else max(1, frame - self._frame)
        self._frame = frame
        for t in self.tracks:
            done = known.get(t.id) if known else None
            t.s, t.P = done if done is not None else self.ahead(t.s, t.P, steps)

    def ahead(self, s: np.ndarray, P: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """State (4,) and covariance (4, 4) predicted ``steps`` frames on."""
        for _ in range(steps):
            s = self._F @ s
            P = self._F @ P @ self._F.T + self._Q
        return s, P

    def take(self, frame: int, meas: list[PersonMeasurement]) -> list[Track]:
        """One scan of detections at the (predicted) ``frame``: assigned ones correct their
        track, the others start one. Several scans may share a frame (the fleet replica of
        :mod:`swarm.tracking.replica` takes one robot's reports after another's). Returns
        the track of each detection, in detection order."""
        matched: dict[int, Track] = {}
        for ti, mi in self.match(meas):
            t = self.tracks[ti]
            self.correct(frame, t, meas[mi])
            matched[mi] = t
        for mi, m in enumerate(meas):
            if mi not in matched:
                matched[mi] = self.birth(frame, m)
        return [matched[i] for i in range(len(meas))]

    def correct(self, frame: int, t: Track, m: PersonMeasurement) -> None:
        """Track ``t`` takes detection ``m`` at ``frame``."""
        self.correct_point(frame, t, m.point())

    def correct_point(self, frame: int, t: Track, z: Point) -> None:
        """:meth:`correct` with a measurement in plain floats (the fleet replica's fused
        reports)."""
        self._correct(t, z)
        t.gap_frames = frame - t.last
        t.last, t.hits = frame, t.hits + 1

    def prune(self, frame: int) -> list[Track]:
        """End the tracks unseen for longer than ``max_gap_s``; returns those ended."""
        gap = round(self.cfg.max_gap_s / self.cfg.dt_s)
        ended = [t for t in self.tracks if frame - t.last > gap]
        if ended:
            self.tracks = [t for t in self.tracks if frame - t.last <= gap]
        return ended

    def match(self, meas: list[PersonMeasurement]) -> list[tuple[int, int]]:
        """The (track index, detection index) pairs of the gated Hungarian assignment."""
        if not self.tracks or not meas:
            return []
        return assign(self.cost_matrix(meas))

    def cost_matrix(self, meas: Sequence[PersonMeasurement],
                    tracks: Sequence[Track] | None = None) -> np.ndarray:
        """(tracks, detections) assignment cost, FORBIDDEN outside the gates; ``tracks``: this
        tracker's own unless given (the same gates and costs for another set of tracks)."""
        return self.point_costs([m.point() for m in meas], tracks)

    def point_costs(self, points: Sequence[Point], tracks: Sequence[Track] | None = None
                    ) -> np.ndarray:
        """:meth:`cost_matrix` of measurements given in plain floats (:data:`Point`)."""
        cfg = self.cfg
        tracks = self.tracks if tracks is None else tracks
        # A handful of tracks and detections: plain floats beat NumPy's per-call overhead.
        c = np.full((len(tracks), len(points)), FORBIDDEN)
        for i, t in enumerate(tracks):
            tx, ty = t.s[:2].tolist()
            (pxx, pxy), (_, pyy) = t.P[:2, :2].tolist()
            tapp = t.app.tolist()
            for j, (mx, my, rxx, rxy, ryy, app) in enumerate(points):
                da = math.dist(app, tapp)
                if da > cfg.app_gate:
                    continue
                d2, logdet = mahalanobis2(mx - tx, my - ty, pxx + rxx, pxy + rxy, pyy + ryy)
                if d2 > cfg.gate_chi2:
                    continue
                # Negative log-likelihood up to a constant: the log-det term keeps a vague
                # (long-coasting) track from winning a detection that a fresh one explains.
                c[i, j] = 0.5 * d2 + 0.5 * logdet + 0.5 * (da / cfg.app_sigma) ** 2
        return c

    def _correct(self, t: Track, z: Point) -> None:
        # Position-only measurement (H = [I 0]), in plain floats: NumPy's per-call overhead
        # on 4x4 matrices was most of the cost, and this runs per person per frame (the fleet
        # replica's tracks too). Gain K = P[:, :2] S^-1 with the 2x2 innovation covariance
        # S = P[:2, :2] + R inverted in closed form.
        p = t.P.tolist()
        mx, my, r00, r01, r11, app = z
        a, b, d = p[0][0] + r00, p[0][1] + r01, p[1][1] + r11
        det = a * d - b * b
        ia, ib, id_ = d / det, -b / det, a / det
        K = [(row[0] * ia + row[1] * ib, row[0] * ib + row[1] * id_) for row in p]
        s = t.s.tolist()
        zx, zy = mx - s[0], my - s[1]
        t.s = np.array([si + k0 * zx + k1 * zy for si, (k0, k1) in zip(s, K, strict=True)])
        # P' = P - K S K^T = P - K P[:2, :], each entry of the upper triangle computed once
        # and mirrored. Not P - KHP as a matrix product: after a gap of a few frames (a peer
        # that skips late frames, a camera that drops some) the predicted P dwarfs the thin
        # ray-shaped R, and the product's two triangles, rounded apart, grew into an
        # asymmetric, indefinite P within a few hundred updates (a log of a negative
        # determinant in the gate). Symmetric by construction, this stays positive definite
        # as Joseph's form (I - KH) P (I - KH)^T + K R K^T did, at a third of its products
        # (tests/swarm/tracking/test_tracker.py checks both).
        out = [[0.0] * 4 for _ in range(4)]
        for i in range(4):
            ki0, ki1 = K[i]
            pi = p[i]
            for j in range(i, 4):
                pj = p[j]
                out[i][j] = out[j][i] = pi[j] - ki0 * pj[0] - ki1 * pj[1]
        t.P = np.array(out)
        al = self.cfg.app_alpha
        t.app = np.array([(1 - al) * a + al * b
                          for a, b in zip(t.app.tolist(), app, strict=True)])

    def birth(self, frame: int, m: PersonMeasurement) -> Track:
        """A new track from detection ``m``."""
        v0 = self.cfg.init_speed_std ** 2
        P = np.zeros((4, 4))
        P[:2, :2] = m.cov
        P[2, 2] = P[3, 3] = v0
        t = Track(self._next_id, np.array([m.xy[0], m.xy[1], 0.0, 0.0]), P, m.app.copy(),
                  born=frame, last=frame)
        self._next_id += 1
        self.tracks.append(t)
        return t
