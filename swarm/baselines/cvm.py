r"""Constant-velocity baseline: Kalman-track the head on the floor, extrapolate, nearest station.

Per robot and human, the head is placed on the floor: bearing from the head pixel (mean of the
nose, eyes and ears keypoints above the keypoint threshold; the box centre if none), range from
the box's bottom-centre (:mod:`swarm.geometry`), world frame from the robot pose. A Kalman
filter with state :math:`s = (x, y, \dot x, \dot y)` and

.. math::
    s_{k+1} = F s_k + w, \quad F = \begin{bmatrix} I & \Delta t\, I \\ 0 & I \end{bmatrix},
    \quad w \sim \mathcal{N}(0, Q), \qquad z_k = [I\ 0]\, s_k + \nu,\ \nu \sim \mathcal{N}(0, r^2 I)

(:math:`Q` the white-acceleration model with density :math:`q`) tracks it. The velocity averaged
over the last 12 filtered states, :math:`\bar v`, extrapolates the position
:math:`\hat p = p_k + \tau \bar v` by the horizon :math:`\tau` (the models' forecast horizon,
1 s; a horizon tuned on training data gives the stronger ``cvm_tuned`` variant), and the
prediction is the station whose work spot is nearest to :math:`\hat p`. The filter coasts over
short gaps and restarts after ``max_gap_frames`` unseen frames.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarm.geometry import floor_from_boxes, robot_to_world
from swarm.keypoints import KEYPOINT_MIN_CONF, human_box_index
from swarm.observation import FrameObservation

# Nose, eyes, ears in COCO order.
HEAD_KEYPOINTS = (0, 1, 2, 3, 4)


@dataclass(frozen=True)
class CVMConfig:
    fps: float = 10.0
    # The paper averages the velocity over 12 past states.
    history_states: int = 12
    # Extrapolation horizon. Training sets it to the models' forecast horizon (1 s: frames
    # t+1..t+10), as the paper forecasts over the same horizon as its GRUs.
    horizon_s: float = 1.0
    # The horizon that scored best on training data (None: not fitted), for the stronger
    # tuned variant that evaluation reports beside the paper's.
    tuned_horizon_s: float | None = None
    # White-acceleration density: walkers change speed by ~1 m/s within a second or two.
    process_noise_mps2: float = 1.0
    # Spread of a monocular flat-floor fix at a few metres of range.
    meas_noise_m: float = 0.4
    # Longer than this unseen, the track is dropped and restarted at the next sighting.
    max_gap_frames: int = 10

    def __post_init__(self) -> None:
        if self.tuned_horizon_s is not None and self.tuned_horizon_s < 0:
            raise ValueError(f"invalid CVMConfig {self}")
        if self.fps <= 0 or self.history_states < 1 or self.horizon_s < 0:
            raise ValueError(f"invalid CVMConfig {self}")
        if self.process_noise_mps2 <= 0 or self.meas_noise_m <= 0 or self.max_gap_frames < 0:
            raise ValueError(f"invalid CVMConfig {self}")


def head_floor_xy(obs: FrameObservation, human: int) -> np.ndarray | None:
    """World (2,) floor position of ``human``'s head seen by ``obs``'s robot, None if unseen."""
    i = human_box_index(obs, human)
    if i is None:
        return None
    box = obs.boxes_px[i]
    floor = floor_from_boxes(box[None], obs.classes[i:i + 1], obs.camera, obs.pose)
    u = 0.5 * (float(box[0]) + float(box[2]))
    kp = obs.keypoints.get(human)
    if kp is not None:
        head = kp[list(HEAD_KEYPOINTS)]
        ok = head[:, 2] >= KEYPOINT_MIN_CONF
        if np.any(ok):
            u = float(head[ok, 0].mean())
    bearing = np.arctan2(-(u - obs.camera.cx_px) / obs.camera.fx_px, 1.0)
    r = float(floor.range_m[0])
    wx, wy = robot_to_world(np.array([r * np.cos(bearing)]), np.array([r * np.sin(bearing)]),
                            obs.pose)
    return np.array([wx[0], wy[0]], dtype=np.float64)


class ConstantVelocityModel:
    """Batched constant-velocity Kalman tracker and nearest-station predictor."""

    def __init__(self, config: CVMConfig | None = None) -> None:
        self.config = config or CVMConfig()

    def _matrices(self) -> tuple[np.ndarray, np.ndarray, float]:
        dt = 1.0 / self.config.fps
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        q = self.config.process_noise_mps2
        q1 = np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]) * q
        Q = np.zeros((4, 4))
        Q[np.ix_([0, 2], [0, 2])] = q1
        Q[np.ix_([1, 3], [1, 3])] = q1
        return F, Q, self.config.meas_noise_m**2

    def track(self, meas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filter measurements (B, T, 2) world metres, NaN where unseen.

        Returns position (B, T, 2) and mean velocity over the last ``history_states``
        filtered states (B, T, 2); both NaN where no track is alive.
        """
        meas = np.asarray(meas, dtype=np.float64)
        B, T, _ = meas.shape
        F, Q, r2 = self._matrices()
        s = np.zeros((B, 4))
        P = np.tile(np.eye(4), (B, 1, 1))
        alive = np.zeros(B, dtype=bool)
        gap = np.zeros(B, dtype=np.int64)
        hist = self.config.history_states
        vel_hist = np.full((B, hist, 2), np.nan)
        pos_out = np.full((B, T, 2), np.nan)
        vel_out = np.full((B, T, 2), np.nan)
        for t in range(T):
            z = meas[:, t]
            seen = np.all(np.isfinite(z), axis=-1)
            # Predict for live tracks.
            s[alive] = s[alive] @ F.T
            P[alive] = F @ P[alive] @ F.T + Q
            gap = np.where(seen, 0, gap + 1)
            dead = alive & ~seen & (gap > self.config.max_gap_frames)
            alive &= ~dead
            vel_hist[dead] = np.nan
            # Start new tracks at rest on the first sighting.
            new = seen & ~alive
            if np.any(new):
                s[new] = 0.0
                s[new, :2] = z[new]
                P[new] = np.diag([r2, r2, 1.0, 1.0])
                vel_hist[new] = np.nan
            upd = seen & alive
            if np.any(upd):
                Pu = P[upd]
                S = Pu[:, :2, :2] + r2 * np.eye(2)
                K = Pu[:, :, :2] @ np.linalg.inv(S)
                innov = z[upd] - s[upd, :2]
                s[upd] = s[upd] + np.einsum("bij,bj->bi", K, innov)
                P[upd] = Pu - K @ Pu[:, :2, :]
            alive |= new
            vel_hist = np.roll(vel_hist, -1, axis=1)
            vel_hist[:, -1] = np.where(alive[:, None], s[:, 2:], np.nan)
            pos_out[alive, t] = s[alive, :2]
            with np.errstate(invalid="ignore"):
                cnt = np.sum(np.isfinite(vel_hist[..., 0]), axis=1)
                mean_v = np.nansum(vel_hist, axis=1) / np.maximum(cnt, 1)[:, None]
            vel_out[alive, t] = mean_v[alive]
        return pos_out, vel_out

    def predict(self, meas: np.ndarray, stations: np.ndarray,
                horizon_s: float | None = None) -> np.ndarray:
        """(B, T, 2) measurements, (A, 2) station work spots -> (B, T) int action, -1 unseen.

        Predictions are only made on frames with a measurement (the robot sees the human).
        """
        horizon = self.config.horizon_s if horizon_s is None else horizon_s
        return self.predict_horizons(meas, stations, (horizon,))[0]

    def predict_horizons(self, meas: np.ndarray, stations: np.ndarray,
                         horizons_s: Sequence[float]) -> list[np.ndarray]:
        """:meth:`predict` for several horizons, filtering the measurements once."""
        pos, vel = self.track(meas)
        valid = np.all(np.isfinite(meas), -1)
        return [nearest_station(pos + h * vel, stations, valid) for h in horizons_s]

    def fit_horizon(self, meas: Sequence[np.ndarray], labels: Sequence[np.ndarray],
                    stations: Sequence[np.ndarray],
                    candidates_s: Sequence[float] = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0,
                                                     10.0),
                    ) -> tuple[float, dict[float, float]]:
        """Pick the horizon with the best accuracy on training episodes.

        meas[i] (B_i, T_i, 2), labels[i] (B_i, T_i) int, stations[i] (4, 2).
        Returns (best horizon, {horizon: accuracy}).
        """
        tracks = [self.track(m) for m in meas]
        scores: dict[float, float] = {}
        for h in candidates_s:
            hit = tot = 0
            for (pos, vel), m, y, st in zip(tracks, meas, labels, stations, strict=True):
                pred = nearest_station(pos + h * vel, st, np.all(np.isfinite(m), -1))
                ok = pred >= 0
                hit += int(np.sum(pred[ok] == np.asarray(y)[ok]))
                tot += int(np.sum(ok))
            scores[float(h)] = hit / max(tot, 1)
        best = max(scores, key=lambda k: (scores[k], -k))
        return best, scores


def nearest_station(points: np.ndarray, stations: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """points (..., 2), stations (A, 2), valid (...) -> (...) int64 nearest index, -1 invalid."""
    st = np.asarray(stations, dtype=np.float64)
    d = np.linalg.norm(np.nan_to_num(points)[..., None, :] - st, axis=-1)
    out = np.argmin(d, axis=-1).astype(np.int64)
    ok = valid & np.all(np.isfinite(points), axis=-1)
    return np.where(ok, out, -1)
