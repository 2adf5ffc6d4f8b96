"""The node feature extractors by name: ``BankConfig.extractor`` selects one here.

The registry sits above both :mod:`swarm.features` (the geometric extractors) and
:mod:`swarm.appearance` (the image-crop ones, which build on ``"simple"``), so that neither of
those imports the other's module back. A new extractor is one ``register_extractor`` call.
"""

from __future__ import annotations

from collections.abc import Callable

from swarm.appearance import ColourHistogramFeatures, ResNet50Features
from swarm.features import (
    BasicNodeFeatures,
    NodeFeatureExtractor,
    RelationalNodeFeatures,
    SimpleNodeFeatures,
)

_REGISTRY: dict[str, Callable[[], NodeFeatureExtractor]] = {
    "simple": SimpleNodeFeatures,
    "basic": BasicNodeFeatures,
    "relational": RelationalNodeFeatures,
    # Appearance from the image crops (swarm.appearance): they need FrameObservation.image.
    "colorhist": ColourHistogramFeatures,
    "resnet50": ResNet50Features,  # needs torchvision (AppearanceUnavailableError else)
}


def register_extractor(name: str, factory: Callable[[], NodeFeatureExtractor]) -> None:
    """Make ``factory`` selectable as ``BankConfig.extractor = name``."""
    if name in _REGISTRY:
        raise ValueError(f"node feature extractor {name!r} is already registered")
    _REGISTRY[name] = factory


def get_extractor(name: str = "simple") -> NodeFeatureExtractor:
    """A fresh extractor registered under ``name`` (KeyError lists the known names)."""
    try:
        return _REGISTRY[name]()
    except KeyError:
        raise KeyError(f"unknown node feature extractor {name!r}; "
                       f"known: {sorted(_REGISTRY)}") from None


def available_extractors() -> list[str]:
    return sorted(_REGISTRY)
