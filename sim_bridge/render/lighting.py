"""Per-episode lighting: one directional light plus ambient, an exposure gain and a colour cast.

Lambert shading per face, ``shade = ambient + diffuse * max(0, n . l)``, times the exposure, per
channel times the tint. Drawn once per episode from the episode's seed so that the pixel
detector meets halls that are brighter, dimmer, warmer or cooler than the ones it was fitted
on, as a real camera does over a day.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Lighting:
    ambient: float = 0.55
    diffuse: float = 0.45
    # Unit vector towards the light (world frame, z up).
    direction: tuple[float, float, float] = (0.35, 0.25, 0.90)
    exposure: float = 1.0
    # Per-channel RGB multipliers (white balance error of the camera).
    tint_rgb: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        if not (0.0 <= self.ambient <= 1.5 and 0.0 <= self.diffuse <= 1.5):
            raise ValueError("ambient and diffuse must be in [0, 1.5]")
        if not 0.2 <= self.exposure <= 3.0:
            raise ValueError(f"exposure must be in [0.2, 3], got {self.exposure}")
        n = float(np.linalg.norm(self.direction))
        if not 0.99 < n < 1.01:
            raise ValueError("direction must be a unit vector")

    @classmethod
    def draw(cls, rng: np.random.Generator) -> Lighting:
        """A random hall light: sun or lamps from 35-70 degrees up, any azimuth."""
        elev = rng.uniform(np.radians(35.0), np.radians(70.0))
        az = rng.uniform(-np.pi, np.pi)
        d = (float(np.cos(elev) * np.cos(az)), float(np.cos(elev) * np.sin(az)),
             float(np.sin(elev)))
        tint = np.clip(1.0 + rng.normal(0.0, 0.03, 3), 0.9, 1.1)
        return cls(ambient=float(rng.uniform(0.45, 0.62)), diffuse=float(rng.uniform(0.35, 0.5)),
                   direction=d, exposure=float(rng.uniform(0.88, 1.1)),
                   tint_rgb=(float(tint[0]), float(tint[1]), float(tint[2])))

    def shade(self, normals: np.ndarray) -> np.ndarray:
        """(N,) brightness factor of faces with unit normals (N, 3)."""
        lam = np.clip(np.asarray(normals, dtype=np.float64) @ np.asarray(self.direction), 0, None)
        return (self.ambient + self.diffuse * lam) * self.exposure

    def bgr(self, albedo_rgb: tuple[float, float, float] | np.ndarray, shade: float
            ) -> tuple[float, float, float]:
        """8-bit BGR colour (cv2 order) of an albedo under a given shade."""
        c = np.clip(np.asarray(albedo_rgb) * np.asarray(self.tint_rgb) * shade, 0.0, 1.0) * 255.0
        return (float(c[2]), float(c[1]), float(c[0]))
