"""Camera image degradation for the sensor-noise study: blur, white noise, motion blur, JPEG.

Applied in the order a real camera damages an image: motion blur (the robot or the worker moved
during exposure), optical defocus (Gaussian blur), sensor noise (additive white Gaussian noise),
then lossy compression on the way out. Noise is in 8-bit intensity units: a standard deviation
of 5 adds N(0, 5^2) to every channel of every pixel on the 0..255 scale, before rounding and
clipping. The paper gives no units for its "white noise of standard deviation 0.5 / 3 / 5"; we
choose our levels by the damage they do to detection (docs/camera.md), not by those numbers.

Randomness comes from the caller's ``numpy.random.Generator`` only, so one seed gives the same
damaged images.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DegradeConfig:
    # Side of the Gaussian blur kernel in pixels: odd, 0 = no blur (sigma follows OpenCV's
    # rule for the kernel size: 0.8 px for k = 3, 1.1 px for k = 5).
    blur_kernel_px: int = 0
    # Standard deviation of additive white noise, 8-bit intensity units (0..255 scale).
    noise_std_8bit: float = 0.0
    # Length of a linear motion-blur kernel in pixels (0 = none), direction random per frame.
    motion_blur_px: int = 0
    # JPEG quality 1..100 applied last; 0 = no compression.
    jpeg_quality: int = 0

    def __post_init__(self) -> None:
        k = self.blur_kernel_px
        if k < 0 or (k > 0 and k % 2 == 0) or k == 1:
            raise ValueError(f"blur_kernel_px must be 0 or an odd number >= 3, got {k}")
        if not 0.0 <= self.noise_std_8bit <= 255.0:
            raise ValueError(f"noise_std_8bit must be in [0, 255], got {self.noise_std_8bit}")
        if self.motion_blur_px < 0:
            raise ValueError("motion_blur_px must be >= 0")
        if not 0 <= self.jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality must be 0 (off) or 1..100, got {self.jpeg_quality}")

    @property
    def clean(self) -> bool:
        return (self.blur_kernel_px == 0 and self.noise_std_8bit == 0 and
                self.motion_blur_px == 0 and self.jpeg_quality == 0)


def degrade(image: np.ndarray, cfg: DegradeConfig, rng: np.random.Generator) -> np.ndarray:
    """A damaged copy of ``image`` (H, W, 3) uint8; the input is left untouched."""
    if cfg.clean:
        return image.copy()
    out = image
    if cfg.motion_blur_px > 1:
        out = cv2.filter2D(out, -1, _motion_kernel(cfg.motion_blur_px,
                                                   float(rng.uniform(0.0, np.pi))))
    if cfg.blur_kernel_px:
        k = cfg.blur_kernel_px
        out = cv2.GaussianBlur(out, (k, k), 0)
    if cfg.noise_std_8bit > 0:
        noise = rng.standard_normal(out.shape, dtype=np.float32) * np.float32(cfg.noise_std_8bit)
        out = np.clip(out.astype(np.float32) + noise, 0, 255).round().astype(np.uint8)
    if cfg.jpeg_quality:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, cfg.jpeg_quality])
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        out = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return out if out is not image else image.copy()


def _motion_kernel(length_px: int, angle_rad: float) -> np.ndarray:
    """A normalised line kernel of ``length_px`` at ``angle_rad``."""
    k = np.zeros((length_px, length_px), np.float32)
    c = (length_px - 1) / 2.0
    d = np.array([np.cos(angle_rad), np.sin(angle_rad)]) * c
    cv2.line(k, (round(c - d[0]), round(c - d[1])), (round(c + d[0]), round(c + d[1])), 1.0, 1)
    return k / k.sum()
