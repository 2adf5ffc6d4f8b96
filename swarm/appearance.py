r"""Appearance node features from the image crops of the detections (issue 6).

Both extractors append an appearance block to the default ``"simple"`` features (F = 63) and
read each node's box crop from ``FrameObservation.image``, the camera image the detections were
made in. That image exists only in memory, in a process that renders or captures it (the
simulator's rendering worlds attach it); it is not on the wire nor in episode files, so a bank
trained on these features must be fed by a process that has the pixels. None is shipped.

``"colorhist"`` (F = 63 + 24): per colour channel (R, G, B) an 8-bin histogram of the crop's
pixels, each channel's histogram normalised to sum 1 (an empty crop gives zeros). Cheap and
dependency-free; where the mean RGB colour of ``"simple"`` sees one brownish blob, the
histogram tells a two-tone crate from a uniform pallet, and a noisy crop from a clean one.

``"resnet50"`` (F = 63 + 2048): the global-average-pooled ResNet50 features of the crop resized
to 224 x 224 (ImageNet weights, normalisation). Only when torchvision is importable (an
optional extra, never required); otherwise building it raises ``AppearanceUnavailableError``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from swarm.features import SimpleNodeFeatures
from swarm.geometry import FloorPoints
from swarm.observation import FrameObservation

HIST_BINS = 8


class MissingImageError(ValueError):
    """The observation carries no camera image, so there are no crops to describe."""


class AppearanceUnavailableError(ImportError):
    """An optional appearance extractor's dependency is not installed."""


def box_crops(obs: FrameObservation, nodes: np.ndarray) -> list[np.ndarray]:
    """The (h, w, 3) BGR crop of each node's box, clipped to the image (possibly empty)."""
    img = obs.image
    if img is None:
        raise MissingImageError(
            f"{obs.robot} frame {obs.frame}: appearance features need the camera image "
            "(FrameObservation.image); episodes on disk and wire frames carry none")
    h, w = img.shape[:2]
    if (w, h) != (obs.camera.width_px, obs.camera.height_px):
        raise MissingImageError(f"image is {w}x{h}, the camera model says "
                                f"{obs.camera.width_px}x{obs.camera.height_px}")
    out = []
    for box in obs.boxes_px[nodes]:
        x1, y1 = (int(np.clip(np.floor(v), 0, n)) for v, n in zip(box[:2], (w, h), strict=True))
        x2, y2 = (int(np.clip(np.floor(v) + 1, 0, n)) for v, n in zip(box[2:], (w, h),
                                                                        strict=True))
        out.append(img[y1:y2, x1:x2])
    return out


def colour_histogram(crop: np.ndarray, bins: int = HIST_BINS) -> np.ndarray:
    """(3 * bins,) float32: R, G, B histograms of a BGR uint8 crop, each summing to 1."""
    px = crop.reshape(-1, 3)
    if len(px) == 0:
        return np.zeros(3 * bins, np.float32)
    idx = (px.astype(np.int32) * bins) >> 8  # 0..bins-1 for 0..255
    hists = [np.bincount(idx[:, c], minlength=bins) for c in (2, 1, 0)]  # RGB order
    return (np.concatenate(hists) / len(px)).astype(np.float32)


class ColourHistogramFeatures(SimpleNodeFeatures):
    """``"simple"`` plus 8-bin R, G, B histograms of each node's crop, F = 87."""

    name = "colorhist"
    dim = SimpleNodeFeatures.dim + 3 * HIST_BINS

    def __call__(self, obs: FrameObservation, nodes: np.ndarray,
                 floor: FloorPoints) -> np.ndarray:
        base = super().__call__(obs, nodes, floor)
        hist = np.stack([colour_histogram(c) for c in box_crops(obs, nodes)]) if len(nodes) \
            else np.zeros((0, 3 * HIST_BINS), np.float32)
        return np.concatenate([base, hist], axis=1)


class ResNet50Features(SimpleNodeFeatures):
    """``"simple"`` plus pooled ResNet50 features of each node's crop, F = 63 + 2048."""

    name = "resnet50"
    dim = SimpleNodeFeatures.dim + 2048

    def __init__(self) -> None:
        try:
            import torch
            import torchvision
        except ImportError as exc:
            raise AppearanceUnavailableError(
                "the 'resnet50' node feature extractor needs torchvision, an optional extra "
                "(pip install torchvision); the default 'simple' and 'colorhist' need "
                "nothing more") from exc
        weights = torchvision.models.ResNet50_Weights.DEFAULT
        net = torchvision.models.resnet50(weights=weights)
        net.fc = torch.nn.Identity()
        self._net: Any = net.eval()
        self._torch = torch
        self._mean = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
        self._std = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)

    def __call__(self, obs: FrameObservation, nodes: np.ndarray,
                 floor: FloorPoints) -> np.ndarray:
        torch = self._torch
        base = super().__call__(obs, nodes, floor)
        crops = box_crops(obs, nodes)
        x = torch.zeros((len(crops), 3, 224, 224))
        for i, c in enumerate(crops):
            if c.size == 0:
                continue
            t = torch.from_numpy(np.ascontiguousarray(c[..., ::-1])).permute(2, 0, 1)[None]
            x[i] = torch.nn.functional.interpolate(t.float() / 255.0, size=(224, 224),
                                                   mode="bilinear", align_corners=False)[0]
        with torch.no_grad():
            feat = self._net((x - self._mean) / self._std).numpy().astype(np.float32)
        return np.concatenate([base, feat], axis=1)
