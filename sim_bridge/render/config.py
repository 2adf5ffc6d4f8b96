"""Render settings and the camera model of the image actually produced."""

from __future__ import annotations

from dataclasses import dataclass

from swarm.observation import CameraModel


@dataclass(frozen=True)
class RenderConfig:
    """How each robot's camera view is drawn.

    The default 320 x 240 keeps render plus pixel detection of 4 robots within 10 Hz on a
    2-core machine; the intrinsics are scaled with the size (same 100 degree field of view).
    """

    width_px: int = 320
    height_px: int = 240
    # Height of the hall's walls; above them the dark roof fills the view.
    wall_height_m: float = 4.0
    # Side of the floor tiles whose faint joints give the floor its perspective cue.
    tile_m: float = 1.0
    # Nothing nearer than this to the optical centre is drawn (near clipping plane).
    near_m: float = 0.1
    # Anti-aliased edges: nicer pictures, about 30% slower.
    antialias: bool = False
    # Draw a new light (direction, ambient, exposure, tint) per episode; False: one fixed light.
    vary_lighting: bool = True

    def __post_init__(self) -> None:
        if not (16 <= self.width_px <= 4096 and 16 <= self.height_px <= 4096):
            raise ValueError(f"image size must be 16..4096 px, got {self.width_px}x"
                             f"{self.height_px}")
        if self.wall_height_m <= 0 or self.tile_m <= 0:
            raise ValueError("wall_height_m and tile_m must be positive")
        if not 0.01 <= self.near_m <= 1.0:
            raise ValueError(f"near_m must be in [0.01, 1] m, got {self.near_m}")


def render_camera(cam: CameraModel, cfg: RenderConfig) -> CameraModel:
    """``cam`` scaled to the rendered image size (same field of view, same mount, same range)."""
    sx = cfg.width_px / cam.width_px
    sy = cfg.height_px / cam.height_px
    return CameraModel(
        fx_px=cam.fx_px * sx, fy_px=cam.fy_px * sy, cx_px=cam.cx_px * sx, cy_px=cam.cy_px * sy,
        width_px=cfg.width_px, height_px=cfg.height_px, mount_height_m=cam.mount_height_m,
        range_m=cam.range_m)
