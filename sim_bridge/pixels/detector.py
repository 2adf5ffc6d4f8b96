"""The pixel detector: workers and station objects found from the camera image alone.

It never sees the world: only the image, the camera model (intrinsics and mount height, as a
calibrated robot knows them) and the robot's own pose. Steps:

1. every pixel gets a surface label from the fitted colour table (``colour_model``);
2. each clothing colour that forms a figure gives a worker, id = colour index + 1
   (``people``), confidence from the evidence (size, fill of the box, head found, purity);
3. a small CNN reads each worker's crop and returns the 17 keypoints with a visibility each
   (``pose``, ``nets``); the box reaches down to the predicted feet, so that the box bottom
   marks the floor point even when the legs are hidden;
4. furniture is looked for at half resolution (area averaging halves the noise, as a detector's
   coarse feature maps do; large surfaces survive damage better than a thin figure): its
   components are classified by a small MLP from their label mix, shape, size on the floor and
   context (``components``); same-class pieces that overlap are merged.

Output is a ``FrameObservation`` exactly as ``GeometricDetector`` makes it, visibility from
``sim_bridge.detector.visibility_ratio``. Blur and noise are not known to it: they damage the
labels, the figures and the crops, and the detections fall off on their own.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from sim_bridge.detector import visibility_ratio
from sim_bridge.pixels.colour_model import ColourModel
from sim_bridge.pixels.components import Component, component_features, find_components
from sim_bridge.pixels.model import PixelModel, load_model
from sim_bridge.pixels.nets import keypoint_cnn, mlp
from sim_bridge.pixels.people import (
    NUM_PERSON_FEATURES,
    PersonBlob,
    find_people,
    person_features,
)
from sim_bridge.pixels.pose import keypoints_to_pixels, person_crop, person_window
from swarm.classes import ObjectClass
from swarm.observation import CameraModel, FrameObservation

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PixelDetectorConfig:
    # Objects whose class probability is below this are dropped.
    min_object_prob: float = 0.4
    # Figures the verifier believes less than this are not reported.
    min_person_prob: float = 0.5
    # Upper bound on object proposals per image (largest first).
    max_candidates: int = 48
    # Same-class pieces are merged when this share of the smaller box lies in the other.
    merge_overlap: float = 0.3
    # Objects reported with less confidence than this are dropped (YOLO's usual 0.25 and a bit).
    min_object_conf: float = 0.3
    # Median filter applied before labelling pixels (odd px; 1 = none).
    median_px: int = 3

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_object_prob < 1.0:
            raise ValueError("min_object_prob must be in [0, 1)")
        if self.max_candidates < 1:
            raise ValueError("max_candidates must be >= 1")
        if not 0.0 < self.merge_overlap <= 1.0:
            raise ValueError("merge_overlap must be in (0, 1]")
        if self.median_px < 1 or self.median_px % 2 == 0:
            raise ValueError("median_px must be an odd number >= 1")


@dataclass
class Analysis:
    """Intermediate results of one image (what the fitting code trains on)."""

    labels: np.ndarray
    gray: np.ndarray
    candidates: list[PersonBlob]
    person_features: np.ndarray
    person_probs: np.ndarray
    people: list[PersonBlob]
    people_probs: np.ndarray
    components: list[Component]       # found at half resolution (boxes in half pixels)
    features: np.ndarray
    half_labels: np.ndarray


class PixelDetector:
    """Detections of workers and objects in one robot's camera image."""

    def __init__(self, model: PixelModel | None = None, num_humans_in_scene: int = 1,
                 config: PixelDetectorConfig | None = None) -> None:
        self.model = model or load_model()
        self.colours = ColourModel(self.model.lut)
        self.num_humans = num_humans_in_scene
        self.cfg = config or PixelDetectorConfig()

    def analyse(self, image_bgr: np.ndarray, cam: CameraModel) -> Analysis:
        if image_bgr.shape[:2] != (cam.height_px, cam.width_px):
            raise ValueError(f"image is {image_bgr.shape[1]}x{image_bgr.shape[0]}, camera model "
                             f"says {cam.width_px}x{cam.height_px}")
        # A 3x3 median first, as a camera pipeline denoises: single-pixel speckle never becomes
        # a surface, edges stay where they are.
        k = self.cfg.median_px
        smooth = cv2.medianBlur(image_bgr, k) if k > 1 else image_bgr
        labels = self.colours.label(smooth)
        gray = cv2.cvtColor(smooth, cv2.COLOR_BGR2GRAY)
        cands = find_people(labels)
        pf = np.stack([person_features(p, labels, gray, cam) for p in cands]) if cands else \
            np.zeros((0, NUM_PERSON_FEATURES), np.float32)
        pp = self.person_probs(pf)
        keep = [i for i, q in enumerate(pp) if q >= self.cfg.min_person_prob]
        people = [cands[i] for i in keep]
        half = cv2.resize(image_bgr, (cam.width_px // 2, cam.height_px // 2),
                          interpolation=cv2.INTER_AREA)
        if k > 1:
            half = cv2.medianBlur(half, k)
        half_labels = self.colours.label(half)
        half_cam = half_camera(cam)
        comps = find_components(half_labels, half, self.cfg.max_candidates)
        feats = component_features(comps, half_labels, half_cam,
                                   [p.box / 2.0 for p in people])
        return Analysis(labels, gray, cands, pf, pp, people, pp[keep], comps, feats,
                        half_labels)

    def detect(self, robot: str, frame: int, t_s: float, pose: np.ndarray, cam: CameraModel,
               image_bgr: np.ndarray) -> FrameObservation:
        a = self.analyse(image_bgr, cam)
        cls_l: list[int] = []
        box_l: list[np.ndarray] = []
        conf_l: list[float] = []
        track_l: list[int] = []
        color_l: list[np.ndarray] = []
        kps: dict[int, np.ndarray] = {}
        for p, q, kp in zip(a.people, a.people_probs, self._keypoints(a), strict=True):
            box = _extend_to_feet(p.box, kp, cam)
            cls_l.append(int(ObjectClass.HUMAN))
            box_l.append(box)
            conf_l.append(_person_conf(p, float(q)))
            track_l.append(p.human_id)
            ys, xs = np.nonzero(p.mask)
            rgb = image_bgr[ys + int(p.box[1]), xs + int(p.box[0]), ::-1].mean(axis=0) / 255.0
            color_l.append(rgb)
            kp[:, 0] = np.clip(kp[:, 0], 0, cam.width_px - 1)
            kp[:, 1] = np.clip(kp[:, 1], 0, cam.height_px - 1)
            kp[:, 2] = np.clip(kp[:, 2], 0.01, 0.99)
            kps[p.human_id] = kp
        for c, b, conf, rgb in self._objects(a):
            cls_l.append(c)
            box_l.append(b)
            conf_l.append(conf)
            track_l.append(-1)
            color_l.append(rgb)
        m = len(cls_l)
        return FrameObservation(
            robot=robot, frame=frame, t_s=t_s, pose=np.asarray(pose, dtype=np.float64),
            camera=cam, classes=np.asarray(cls_l, dtype=np.int64).reshape(m),
            boxes_px=np.asarray(box_l, dtype=np.float32).reshape(m, 4),
            confs=np.asarray(conf_l, dtype=np.float32).reshape(m),
            tracks=np.asarray(track_l, dtype=np.int64).reshape(m),
            colors=np.clip(np.asarray(color_l, dtype=np.float32).reshape(m, 3), 0, 1),
            keypoints=kps,
            visibility=float(visibility_ratio(cls_l, len(a.people), self.num_humans)))

    def _keypoints(self, a: Analysis) -> list[np.ndarray]:
        if not a.people:
            return []
        windows = [person_window(p.box) for p in a.people]
        x = np.stack([person_crop(a.labels, a.gray, p.human_id, w)
                      for p, w in zip(a.people, windows, strict=True)])
        out = keypoint_cnn(x, self.model.kp_convs, self.model.kp_head)
        return [keypoints_to_pixels(o, w) for o, w in zip(out, windows, strict=True)]

    def person_probs(self, feats: np.ndarray) -> np.ndarray:
        """(P,) probability that each candidate figure is a worker (1 without a verifier)."""
        if len(feats) == 0 or not self.model.person_mlp:
            return np.ones(len(feats), np.float32)
        z = mlp((feats - self.model.person_mean) / self.model.person_std, self.model.person_mlp)
        return 1.0 / (1.0 + np.exp(-np.clip(z[:, 1] - z[:, 0], -30, 30)))

    def object_probs(self, feats: np.ndarray) -> np.ndarray:
        """(C, 11) class probabilities of candidates (column 0: not an object)."""
        if len(feats) == 0 or not self.model.object_mlp:
            return np.zeros((len(feats), len(ObjectClass)), np.float32)
        z = mlp((feats - self.model.feat_mean) / self.model.feat_std, self.model.object_mlp)
        z -= z.max(axis=1, keepdims=True)
        e = np.exp(z)
        return e / e.sum(axis=1, keepdims=True)

    def _objects(self, a: Analysis) -> list[tuple[int, np.ndarray, float, np.ndarray]]:
        probs = self.object_probs(a.features)
        cands = []
        view_area = a.half_labels.size
        for comp, p in zip(a.components, probs, strict=True):
            c = int(np.argmax(p))
            if c == 0 or p[c] < self.cfg.min_object_prob:
                continue
            # One colour over (nearly) the whole view is a covered or blinded lens, not an object.
            if _area(comp.box) > 0.9 * view_area:
                continue
            # Back to full-resolution pixels: half-pixel i covers full pixels 2i and 2i + 1.
            box = comp.box * 2.0 + np.array([0.0, 0.0, 1.0, 1.0])
            cands.append([c, box, float(p[c]), 4 * comp.area_px, comp.mean_rgb.copy()])
        merged: list[list] = []
        for cand in sorted(cands, key=lambda t: -t[3]):
            for m in merged:
                if m[0] == cand[0] and self._same_object(cand[1], m[1]):
                    m[1] = np.r_[np.minimum(m[1][:2], cand[1][:2]),
                                 np.maximum(m[1][2:], cand[1][2:])]
                    w = cand[3] / (m[3] + cand[3])
                    m[4] = (1 - w) * m[4] + w * cand[4]
                    m[2] = max(m[2], cand[2])
                    m[3] += cand[3]
                    break
            else:
                merged.append(cand)
        out = []
        for c, box, p, area, rgb in merged:
            side = min(box[2] - box[0], box[3] - box[1]) + 1
            size = float(np.clip((side - 3.0) / 8.0, 0.0, 1.0))
            # Evidence: the classifier's belief, the object's size in the image and how much of
            # its box its own pixels fill (a noisy surface breaks up and fills less).
            fill = float(np.clip(area / _area(box) / 0.6, 0.0, 1.0))
            conf = float(np.clip(0.2 + 0.75 * p * (0.55 + 0.45 * size) * (0.5 + 0.5 * fill),
                                 0.05, 0.99))
            if conf >= self.cfg.min_object_conf:
                out.append((c, box, conf, rgb))
        return out

    def _same_object(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Pieces of one object: overlapping, or touching without making a much larger box
        (two chairs at both ends of a shelf are two chairs)."""
        union = _union_area(a, b)
        if _inside_share(a, b) >= self.cfg.merge_overlap:
            return union <= 1.5 * (_area(a) + _area(b))
        return _gap(a, b) <= 1.0 and union <= 1.3 * (_area(a) + _area(b))


def half_camera(cam: CameraModel) -> CameraModel:
    """The camera model of an image downsampled by 2 (pixel centres kept consistent)."""
    return CameraModel(cam.fx_px / 2, cam.fy_px / 2, (cam.cx_px - 0.5) / 2, (cam.cy_px - 0.5) / 2,
                       cam.width_px // 2, cam.height_px // 2, cam.mount_height_m, cam.range_m)


def _gap(a: np.ndarray, b: np.ndarray) -> float:
    """Pixels between two boxes (0 when they touch or overlap)."""
    return float(max(0.0, max(a[0], b[0]) - min(a[2], b[2]) - 1,
                     max(a[1], b[1]) - min(a[3], b[3]) - 1))


def _area(a: np.ndarray) -> float:
    return float((a[2] - a[0] + 1) * (a[3] - a[1] + 1))


def _union_area(a: np.ndarray, b: np.ndarray) -> float:
    """Area of the box enclosing both boxes."""
    return float((max(a[2], b[2]) - min(a[0], b[0]) + 1) * (max(a[3], b[3]) - min(a[1], b[1]) + 1))


def _inside_share(a: np.ndarray, b: np.ndarray) -> float:
    """Share of box a that lies inside box b (inclusive pixel boxes)."""
    iw = min(a[2], b[2]) - max(a[0], b[0]) + 1
    ih = min(a[3], b[3]) - max(a[1], b[1]) + 1
    if iw <= 0 or ih <= 0:
        return 0.0
    return float(iw * ih / ((a[2] - a[0] + 1) * (a[3] - a[1] + 1)))


def _person_conf(p: PersonBlob, prob: float) -> float:
    """Confidence from the evidence: the verifier's belief, the figure's size, how well it
    fills its box, whether it has a head."""
    x1, y1, x2, y2 = p.box
    h, w = y2 - y1 + 1, x2 - x1 + 1
    size = float(np.clip((h - 6.0) / 30.0, 0.0, 1.0))
    fill = float(np.clip((p.area_px / (h * w) - 0.12) / 0.3, 0.0, 1.0))
    head = 1.0 if p.head_px > 0 else 0.0
    evidence = 0.55 + 0.2 * size + 0.15 * fill + 0.1 * head
    return float(np.clip(0.2 + 0.79 * prob * evidence, 0.05, 0.99))


def _extend_to_feet(box: np.ndarray, kp: np.ndarray, cam: CameraModel) -> np.ndarray:
    """Box reaching down to the predicted feet: a figure whose legs are hidden (behind a
    shelf) or too thin to survive the median (far away) still marks its floor point."""
    x1, y1, x2, y2 = (float(v) for v in box)
    h = y2 - y1 + 1
    feet = float(kp[15:17, 1].max()) + 0.03 * h
    if feet > y2:
        y2 = min(cam.height_px - 1.0, feet, y1 + 3.0 * h)
    return np.array([x1, y1, x2, y2])
