"""The user's own detector: a YOLOv8 / YOLO11 ONNX export on one robot's camera image.

Same call as the pixel detector (``sim_bridge.pixels.detector.PixelDetector``): built once with
the number of workers in the scene, then ``detect(robot, frame, t_s, pose, cam, image_bgr)`` ->
``FrameObservation``. Person rows carry frame-local ids 0..K-1 in ``tracks`` (a camera knows
nothing of who it sees; the robot's tracker names them) and their COCO-17 keypoints when the
model is a pose export; object rows -1. Detections of model classes the class map drops are
counted in ``dropped``, as are detections with NaN or infinite values (never passed on).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim_bridge.detector import visibility_ratio
from sim_bridge.yolo.class_map import default_class_map, load_class_map, resolve_class_map
from sim_bridge.yolo.decode import Detections, decode, letterbox
from sim_bridge.yolo.model import YoloModel, open_model
from swarm.classes import ObjectClass
from swarm.detector_spec import DetectorSpec, parse_detector
from swarm.errors import InputError
from swarm.observation import CameraModel, FrameObservation

log = logging.getLogger(__name__)

# The ``dropped`` key of detections whose values were not finite.
NONFINITE = "(non-finite)"


@dataclass(frozen=True)
class OnnxDetectorConfig:
    # Detections scoring less are dropped (Ultralytics' predict default is 0.25).
    conf_threshold: float = 0.25
    # Boxes of one class overlapping a better one by more than this IoU are suppressed.
    iou_threshold: float = 0.45
    max_detections: int = 100
    # onnxruntime intra-op threads (peers share a small machine).
    threads: int = 1

    def __post_init__(self) -> None:
        if not 0.0 < self.conf_threshold < 1.0:
            raise InputError(f"conf_threshold must be in (0, 1), got {self.conf_threshold}")
        if not 0.0 < self.iou_threshold <= 1.0:
            raise InputError(f"iou_threshold must be in (0, 1], got {self.iou_threshold}")
        if self.max_detections < 1 or self.threads < 1:
            raise InputError("max_detections and threads must be >= 1")


class OnnxDetector:
    """Detections of workers and objects by an ONNX YOLO export, in the swarm's classes."""

    def __init__(self, model_path: str | Path, classes_path: str | Path | None = None,
                 num_humans_in_scene: int = 1, config: OnnxDetectorConfig | None = None) -> None:
        self.cfg = config or OnnxDetectorConfig()
        self.model: YoloModel = open_model(Path(model_path), self.cfg.threads)
        if classes_path is None:
            self.class_map = default_class_map(self.model.names)
        else:
            self.class_map = resolve_class_map(load_class_map(Path(classes_path)),
                                               self.model.names, str(classes_path))
        self.num_humans = num_humans_in_scene
        # Detections of model classes the map drops, per model class name.
        self.dropped: dict[str, int] = {}

    @classmethod
    def from_spec(cls, spec: str | DetectorSpec, num_humans_in_scene: int = 1,
                  config: OnnxDetectorConfig | None = None) -> OnnxDetector:
        """The detector of an ``onnx:MODEL.onnx[,CLASSES.json]`` value of ``--detector``."""
        s = spec if isinstance(spec, DetectorSpec) else parse_detector(spec)
        if s.kind != "onnx":
            raise InputError(f"--detector {s}: not an onnx detector")
        return cls(s.model_path, s.classes_path, num_humans_in_scene, config)

    def infer(self, image_bgr: np.ndarray) -> Detections:
        """The model's detections in image pixels (its own classes, before the class map)."""
        x, lb = letterbox(image_bgr, self.model.input_hw)
        raw = self.model.run(x)
        h, w = image_bgr.shape[:2]
        return decode(raw, self.model.num_classes, self.model.task == "pose", lb, (w, h),
                      self.cfg.conf_threshold, self.cfg.iou_threshold, self.cfg.max_detections)

    def detect(self, robot: str, frame: int, t_s: float, pose: np.ndarray, cam: CameraModel,
               image_bgr: np.ndarray) -> FrameObservation:
        if image_bgr.ndim != 3 or image_bgr.shape[2] != 3 or image_bgr.dtype != np.uint8:
            raise ValueError(f"image has shape {image_bgr.shape} {image_bgr.dtype}, expected "
                             "(H, W, 3) uint8 BGR")
        if image_bgr.shape[:2] != (cam.height_px, cam.width_px):
            raise ValueError(f"image is {image_bgr.shape[1]}x{image_bgr.shape[0]}, camera model "
                             f"says {cam.width_px}x{cam.height_px}")
        d = self.infer(image_bgr)
        if d.nonfinite:
            self.dropped[NONFINITE] = self.dropped.get(NONFINITE, 0) + d.nonfinite
            log.warning("%s frame %d: %d detections with NaN or infinite values dropped",
                        robot, frame, d.nonfinite)
        swarm_cls = self.class_map[d.model_classes]
        for c in d.model_classes[swarm_cls < 0]:
            name = self.model.names[int(c)]
            self.dropped[name] = self.dropped.get(name, 0) + 1
        rows = np.flatnonzero(swarm_cls >= 0)
        classes = swarm_cls[rows]
        persons = classes == int(ObjectClass.HUMAN)
        tracks = np.full(len(rows), -1, dtype=np.int64)
        tracks[persons] = np.arange(int(persons.sum()))
        kps = {}
        if self.model.task == "pose":
            kps = {int(t): d.keypoints[r] for t, r in zip(tracks[persons], rows[persons],
                                                          strict=True)}
        boxes = d.boxes_px[rows]
        return FrameObservation(
            robot=robot, frame=frame, t_s=t_s, pose=np.asarray(pose, dtype=np.float64),
            camera=cam, classes=classes.astype(np.int64), boxes_px=boxes.astype(np.float32),
            confs=d.scores[rows].astype(np.float32), tracks=tracks,
            colors=_box_colours(image_bgr, boxes), keypoints=kps,
            visibility=float(visibility_ratio(classes, min(int(persons.sum()), self.num_humans),
                                              self.num_humans)))


def _box_colours(image_bgr: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(K, 3) mean RGB in [0, 1] of each box's pixels."""
    out = np.zeros((len(boxes), 3), np.float32)
    for i, (x1, y1, x2, y2) in enumerate(boxes):
        crop = image_bgr[int(y1):int(y2) + 1, int(x1):int(x2) + 1]
        if crop.size:
            out[i] = crop.reshape(-1, 3).mean(axis=0)[::-1] / 255.0
    return out
