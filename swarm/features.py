r"""Node features of the star graphs, behind a pluggable extractor interface.

A :class:`NodeFeatureExtractor` turns the N nodes of one graph (detections of one frame, the
human first) into a matrix :math:`X \in \mathbb{R}^{N \times F}`. The default ``"simple"``
extractor uses the detector's attributes only (the paper's "simple attributes"); a learned
extractor (e.g. ResNet50 on the box crops) can be registered (:mod:`swarm.extractors`) and selected
by ``BankConfig.extractor`` without touching the graph builder or the models.

Basic features, F = 27, per node i with floor point :math:`p_i` and human floor point
:math:`p_0` (extractor ``"basic"``):

====================  ====  ===============================================================
block                 dims  value
====================  ====  ===============================================================
class one-hot         11    :math:`e_{c_i}`
box geometry          4     :math:`c_x/W,\ c_y/H,\ w/W,\ h/H`
confidence            1     detector score
range                 1     :math:`\lVert p_i - \text{robot}\rVert / r_{max}`
bearing               2     :math:`\sin\beta_i,\ \cos\beta_i` (robot frame, left positive)
world position        2     :math:`p_i / 10\,\text{m}`
offset to the human   3     :math:`(p_i - p_0)/5\,\text{m},\ \lVert p_i - p_0\rVert / 5\,\text{m}`
colour                3     mean RGB of the box in [0, 1]
====================  ====  ===============================================================

The offset block is zero on the human node itself. The default extractor ``"simple"``
(F = 63) appends two more detector-side attributes:

====================  ====  ===============================================================
viewing ray           2     :math:`\sin(\psi + \beta_i),\ \cos(\psi + \beta_i)`, world frame
                            (:math:`\psi` the robot yaw)
pose keypoints        34    the human's normalised keypoints (:mod:`swarm.keypoints`) on the
                            human node, zeros on objects
====================  ====  ===============================================================

Why: the keypoints tell which way a worker faces *relative to the camera* (face visible or
not, which shoulder is nearer); with the ray's world direction the GCN can turn that into a
heading on the floor, the cue that separates destinations right after a worker leaves a
station, and the embedding passes it on to the peers. Measured effect in docs/models.md.

Appearance from the image crops (:mod:`swarm.appearance`, docs/camera.md): ``"colorhist"``
(F = 87, "simple" + 8-bin R, G, B histograms of each box) and ``"resnet50"`` (F = 2111, only
with torchvision installed). Both need ``FrameObservation.image``; no shipped bank uses them.
The registry of all of them by name is :mod:`swarm.extractors`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from swarm.classes import NUM_CLASSES, NUM_KEYPOINTS
from swarm.geometry import FloorPoints
from swarm.keypoints import keypoint_features
from swarm.observation import FrameObservation

# Scales that bring world coordinates and human-object offsets to O(1) on a factory floor of a
# few tens of metres and station neighbourhoods of a few metres.
WORLD_SCALE_M = 10.0
OFFSET_SCALE_M = 5.0


@runtime_checkable
class NodeFeatureExtractor(Protocol):
    """Maps the nodes of one star graph to a feature matrix.

    ``nodes`` (N,) are indices into the detections of ``obs`` with the human at position 0;
    ``floor`` holds their floor-plane placement (arrays of shape (N,)). Returns (N, dim)
    float32.
    """

    name: str
    dim: int

    def __call__(self, obs: FrameObservation, nodes: np.ndarray,
                 floor: FloorPoints) -> np.ndarray: ...


class BasicNodeFeatures:
    """Detector attributes plus floor-plane geometry (the module's first table), F = 27."""

    name = "basic"
    dim = NUM_CLASSES + 4 + 1 + 1 + 2 + 2 + 3 + 3

    def __call__(self, obs: FrameObservation, nodes: np.ndarray,
                 floor: FloorPoints) -> np.ndarray:
        n = len(nodes)
        cam = obs.camera
        cls = obs.classes[nodes]
        box = obs.boxes_px[nodes].astype(np.float64)
        out = np.zeros((n, BasicNodeFeatures.dim), dtype=np.float32)
        out[np.arange(n), np.clip(cls, 0, NUM_CLASSES - 1)] = 1.0
        k = NUM_CLASSES
        out[:, k + 0] = 0.5 * (box[:, 0] + box[:, 2]) / cam.width_px
        out[:, k + 1] = 0.5 * (box[:, 1] + box[:, 3]) / cam.height_px
        out[:, k + 2] = (box[:, 2] - box[:, 0]) / cam.width_px
        out[:, k + 3] = (box[:, 3] - box[:, 1]) / cam.height_px
        out[:, k + 4] = obs.confs[nodes]
        out[:, k + 5] = floor.range_m / cam.range_m
        out[:, k + 6] = np.sin(floor.bearing_rad)
        out[:, k + 7] = np.cos(floor.bearing_rad)
        out[:, k + 8] = floor.world_x_m / WORLD_SCALE_M
        out[:, k + 9] = floor.world_y_m / WORLD_SCALE_M
        dx = floor.world_x_m - floor.world_x_m[0]
        dy = floor.world_y_m - floor.world_y_m[0]
        out[:, k + 10] = dx / OFFSET_SCALE_M
        out[:, k + 11] = dy / OFFSET_SCALE_M
        out[:, k + 12] = np.hypot(dx, dy) / OFFSET_SCALE_M
        out[0, k + 10:k + 13] = 0.0
        out[:, k + 13:k + 16] = obs.colors[nodes]
        return out


class SimpleNodeFeatures(BasicNodeFeatures):
    """Basic features, the world viewing ray and the human's keypoints (second table), F = 63."""

    name = "simple"
    dim = BasicNodeFeatures.dim + 2 + 2 * NUM_KEYPOINTS

    def __call__(self, obs: FrameObservation, nodes: np.ndarray,
                 floor: FloorPoints) -> np.ndarray:
        base = super().__call__(obs, nodes, floor)
        extra = np.zeros((len(nodes), 2 + 2 * NUM_KEYPOINTS), dtype=np.float32)
        ray = float(obs.pose[2]) + floor.bearing_rad
        extra[:, 0] = np.sin(ray)
        extra[:, 1] = np.cos(ray)
        h = int(obs.tracks[nodes[0]])
        extra[0, 2:] = keypoint_features(obs.keypoints.get(h), obs.boxes_px[nodes[0]])
        return np.concatenate([base, extra], axis=1)


class RelationalNodeFeatures(SimpleNodeFeatures):
    """Simple features without the human's own world position, F = 63.

    Where the worker is on the floor then reaches the embedding only through the graph: the
    object nodes carry their world position and their offset to the worker, and the GCN's
    message passing combines the two. A frame without any object in view locates the worker
    in the robot's frame only (range, bearing, viewing ray), which is what peers add. The
    1D-CNN baseline, which reads the human node alone, gets no world position either.
    """

    name = "relational"

    def __call__(self, obs: FrameObservation, nodes: np.ndarray,
                 floor: FloorPoints) -> np.ndarray:
        out = super().__call__(obs, nodes, floor)
        out[0, WORLD_XY] = 0.0
        return out


# Column slices of the features, for code that reads them back (baselines, tests).
WORLD_XY = slice(NUM_CLASSES + 8, NUM_CLASSES + 10)
OFFSET = slice(NUM_CLASSES + 10, NUM_CLASSES + 13)
VIEW_RAY = slice(BasicNodeFeatures.dim, BasicNodeFeatures.dim + 2)
KEYPOINTS = slice(BasicNodeFeatures.dim + 2, SimpleNodeFeatures.dim)
