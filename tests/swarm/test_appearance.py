"""Appearance node features from image crops: the colour-histogram extractor, the optional
ResNet50 one."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from swarm.appearance import (
    HIST_BINS,
    AppearanceUnavailableError,
    MissingImageError,
    colour_histogram,
)
from swarm.classes import ObjectClass
from swarm.extractors import available_extractors, get_extractor
from swarm.features import SimpleNodeFeatures
from swarm.geometry import floor_from_boxes
from swarm.graph import build_graphs
from swarm.observation import CameraModel, FrameObservation

CAM = CameraModel(40.0, 40.0, 32.0, 24.0, 64, 48, 1.0, 14.0)


def _obs(image: np.ndarray | None) -> FrameObservation:
    kp = np.zeros((17, 3), np.float32)
    kp[:, 0], kp[:, 1], kp[:, 2] = 12.0, np.linspace(10, 40, 17), 0.9
    return FrameObservation(
        robot="r1", frame=3, t_s=0.3, pose=np.zeros(3), camera=CAM,
        classes=np.array([ObjectClass.HUMAN, ObjectClass.CRATE]),
        # The human's box is pure red, the crate's left half blue and right half white.
        boxes_px=np.array([[10, 10, 14, 40], [40, 30, 47, 39]], np.float32),
        confs=np.array([0.9, 0.8], np.float32), tracks=np.array([1, -1]),
        colors=np.zeros((2, 3), np.float32), keypoints={1: kp}, visibility=0.5, image=image)


def _image() -> np.ndarray:
    img = np.zeros((48, 64, 3), np.uint8)
    img[10:41, 10:15] = (0, 0, 255)          # BGR red
    img[30:40, 40:44] = (255, 0, 0)          # blue
    img[30:40, 44:48] = (255, 255, 255)      # white
    return img


def test_histogram_counts_the_crop_pixels_per_channel():
    crop = _image()[30:40, 40:48]
    h = colour_histogram(crop).reshape(3, HIST_BINS)  # R, G, B
    np.testing.assert_allclose(h.sum(axis=1), 1.0)
    # Half the pixels blue (0, 0, 255 in RGB), half white.
    np.testing.assert_allclose(h[0, [0, -1]], [0.5, 0.5])
    np.testing.assert_allclose(h[1, [0, -1]], [0.5, 0.5])
    np.testing.assert_allclose(h[2, -1], 1.0)
    assert not colour_histogram(crop[:0]).any()


def test_colorhist_extractor_extends_simple_with_the_crops_histograms():
    assert "colorhist" in available_extractors()
    ext = get_extractor("colorhist")
    assert ext.dim == SimpleNodeFeatures.dim + 3 * HIST_BINS
    obs = _obs(_image())
    nodes = np.array([0, 1])
    floor = floor_from_boxes(obs.boxes_px[nodes], obs.classes[nodes], obs.camera, obs.pose)
    x = ext(obs, nodes, floor)
    assert x.shape == (2, ext.dim) and x.dtype == np.float32
    np.testing.assert_array_equal(x[:, :SimpleNodeFeatures.dim],
                                  SimpleNodeFeatures()(obs, nodes, floor))
    hist = x[:, SimpleNodeFeatures.dim:].reshape(2, 3, HIST_BINS)
    np.testing.assert_allclose(hist[0, 0, -1], 1.0)  # the human: all red
    np.testing.assert_allclose(hist[0, 2, 0], 1.0)   # ... no blue
    np.testing.assert_allclose(hist[1, 2, -1], 1.0)  # the crate: blue or white, full blue
    # The graph builder takes it as any other extractor.
    graphs = build_graphs(obs, ext)
    assert graphs[1].x.shape == (2, ext.dim)


def test_colorhist_without_an_image_is_a_clear_error():
    obs = _obs(None)
    nodes = np.array([0, 1])
    floor = floor_from_boxes(obs.boxes_px[nodes], obs.classes[nodes], obs.camera, obs.pose)
    with pytest.raises(MissingImageError, match="camera image"):
        get_extractor("colorhist")(obs, nodes, floor)
    with pytest.raises(ValueError, match="image has shape"):
        _obs(np.zeros((48, 64), np.uint8))


@pytest.mark.skipif(importlib.util.find_spec("torchvision") is not None,
                    reason="torchvision installed: the extractor is available")
def test_resnet50_without_torchvision_says_what_is_missing():
    with pytest.raises(AppearanceUnavailableError, match="torchvision"):
        get_extractor("resnet50")
