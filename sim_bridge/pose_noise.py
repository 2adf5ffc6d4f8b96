"""Localisation error of a robot's reported pose: drifting, correlated in time, like odometry.

A real robot's pose estimate is not wrong by fresh white noise every frame: between two
corrections (a scan match, a marker) it drifts, and the error of one frame is nearly that of
the last. Each robot's error on each axis (x, y in metres, yaw in radians) is therefore an
Ornstein-Uhlenbeck process with time constant ``tau_s`` and stationary standard deviation
``std``, advanced once per frame with the exact discretisation

    e[k+1] = a * e[k] + sqrt(1 - a^2) * std * n[k],   a = exp(-dt / tau_s),  n[k] ~ N(0, 1),

and started from its stationary distribution N(0, std^2), so the error has the same
statistics at every frame of an episode (no warm-up). The frame-to-frame correlation is a
(0.990 at 10 Hz and 10 s).
"""

from __future__ import annotations

import numpy as np

DEFAULT_TAU_S = 10.0


class PoseNoise:
    """The pose errors of ``robots`` robots: ``error`` is (robots, 3) x_m, y_m, yaw_rad."""

    def __init__(self, robots: int, std_m: float, std_deg: float, dt_s: float,
                 rng: np.random.Generator, tau_s: float = DEFAULT_TAU_S) -> None:
        if std_m < 0 or std_deg < 0:
            raise ValueError(f"pose noise must be >= 0, got {std_m} m, {std_deg} deg")
        if tau_s <= 0 or dt_s <= 0:
            raise ValueError("tau_s and dt_s must be positive")
        self.std = np.array([std_m, std_m, np.deg2rad(std_deg)], dtype=np.float64)
        self.a = float(np.exp(-dt_s / tau_s))
        self.rng = rng
        self.error = rng.normal(0.0, 1.0, (robots, 3)) * self.std

    @property
    def zero(self) -> bool:
        """True when the process is identically zero (the reported pose is the true one)."""
        return not bool(self.std.any())

    def step(self) -> None:
        """Advance every robot's error by one frame."""
        n = self.rng.normal(0.0, 1.0, self.error.shape)
        self.error = self.a * self.error + np.sqrt(1.0 - self.a ** 2) * self.std * n

    def apply(self, true_pose: np.ndarray, robot: int) -> np.ndarray:
        """The reported pose of robot ``robot``: the true one plus its error (yaw wrapped)."""
        if self.zero:
            return np.asarray(true_pose, dtype=np.float64)
        p = np.asarray(true_pose, dtype=np.float64) + self.error[robot]
        p[2] = (p[2] + np.pi) % (2.0 * np.pi) - np.pi
        return p
