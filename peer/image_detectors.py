"""Detectors a peer runs on camera images itself (``swarm peer --ros2-input images``).

One registry, ``make_image_detector(name, ...)``: each entry returns a callable
``(robot, frame, t_s, pose, camera, image_bgr) -> FrameObservation``. ``pixels`` is the
project's pixel detector (sim_bridge/pixels, image -> detections; it never sees the world),
its persons given frame-local ids as the sim's anonymous frames have them (the colour ids it
finds are the paper's shortcut, not an identity a real camera has). Other detectors (an ONNX
export) register here under their own name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from swarm.observation import CameraModel, FrameObservation

ImageDetector = Callable[[str, int, float, np.ndarray, CameraModel, np.ndarray],
                         FrameObservation]

_REGISTRY: dict[str, Callable[..., ImageDetector]] = {}


def register_image_detector(name: str, factory: Callable[..., ImageDetector]) -> None:
    _REGISTRY[name] = factory


def image_detector_names() -> tuple[str, ...]:
    return tuple(sorted(_REGISTRY))


def make_image_detector(name: str, scene_workers: int = 1, **options: Any) -> ImageDetector:
    """The detector called ``name``; ValueError for an unknown one."""
    factory = _REGISTRY.get(name)
    if factory is None:
        raise ValueError(f"image detector {name!r}: expected one of {image_detector_names()}")
    return factory(scene_workers=scene_workers, **options)


def _pixels(scene_workers: int = 1) -> ImageDetector:
    # Thin adapter: the detector and the anonymisation are image -> detections code; nothing
    # of the simulated world is imported.
    from sim_bridge.identity import anonymize
    from sim_bridge.pixels.detector import PixelDetector

    det = PixelDetector(num_humans_in_scene=scene_workers)

    def detect(robot: str, frame: int, t_s: float, pose: np.ndarray, cam: CameraModel,
               image_bgr: np.ndarray) -> FrameObservation:
        return anonymize(det.detect(robot, frame, t_s, pose, cam, image_bgr))[0]

    return detect


register_image_detector("pixels", _pixels)
