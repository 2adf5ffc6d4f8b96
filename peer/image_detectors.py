"""Detectors a peer runs on camera images itself (``swarm peer --ros2-input images``).

One registry, ``make_image_detector(name, ...)``: each entry returns a callable
``(robot, frame, t_s, pose, camera, image_bgr) -> FrameObservation``. ``pixels`` is the
project's pixel detector (sim_bridge/pixels, image -> detections; it never sees the world),
its persons given frame-local ids as the sim's anonymous frames have them (the colour ids it
finds are the paper's shortcut, not an identity a real camera has). Other detectors (an ONNX
export, ``onnx:MODEL.onnx[,CLASSES.json]``) register under their kind, the part before the
colon; the whole value reaches their factory as ``spec``.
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


def image_detector_kind(name: str) -> str:
    """The registry entry of a detector value: ``onnx:MODEL.onnx`` -> ``onnx``."""
    return name.split(":", 1)[0]


def make_image_detector(name: str, scene_workers: int = 1, **options: Any) -> ImageDetector:
    """The detector called ``name`` (a ``--detector`` value such as ``pixels`` or
    ``onnx:MODEL.onnx[,CLASSES.json]``); ValueError for an unknown one."""
    kind = image_detector_kind(name)
    factory = _REGISTRY.get(kind)
    if factory is None:
        raise ValueError(f"image detector {name!r}: expected one of {image_detector_names()}")
    if kind != name:
        options["spec"] = name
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


def _onnx(scene_workers: int = 1, spec: str = "") -> ImageDetector:
    # The user's YOLO export (sim_bridge/yolo): it checks the model's layouts and class map at
    # construction, so a bad model stops the peer at start; persons get frame-local ids.
    from sim_bridge.yolo.detector import OnnxDetector

    return OnnxDetector.from_spec(spec, num_humans_in_scene=scene_workers).detect


register_image_detector("pixels", _pixels)
register_image_detector("onnx", _onnx)
