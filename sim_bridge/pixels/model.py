"""The fitted parameters of the pixel detector, stored as one ``.npz`` of plain arrays.

Shipped at ``sim_bridge/weights/pixel_detector.npz``; rebuilt with
``python -m sim_bridge.pixels.fit`` (docs/camera.md). No pickles: arrays only.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from sim_bridge.pixels.colour_model import BINS

log = logging.getLogger(__name__)

DEFAULT_MODEL_PATH = Path(__file__).resolve().parent.parent / "weights" / "pixel_detector.npz"
Layers = list[tuple[np.ndarray, np.ndarray]]


@dataclass
class PixelModel:
    lut: np.ndarray                      # (BINS,) uint8 colour label table
    feat_mean: np.ndarray                # (F,) object feature normalisation
    feat_std: np.ndarray
    object_mlp: Layers                   # candidate classifier, 11 outputs (0 = not an object)
    person_mean: np.ndarray              # (P,) person feature normalisation
    person_std: np.ndarray
    person_mlp: Layers                   # figure verifier, 2 outputs (not a worker, a worker)
    kp_convs: Layers                     # keypoint CNN convolutions
    kp_head: Layers                      # keypoint CNN fully connected head
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.lut.shape != (BINS,):
            raise ValueError(f"lut must have shape ({BINS},)")

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, np.ndarray] = {"lut": self.lut, "feat_mean": self.feat_mean,
                                         "feat_std": self.feat_std,
                                         "person_mean": self.person_mean,
                                         "person_std": self.person_std,
                                         "meta": np.array(json.dumps(self.meta))}
        for name, layers in (("obj", self.object_mlp), ("per", self.person_mlp),
                             ("kpc", self.kp_convs), ("kph", self.kp_head)):
            for i, (w, b) in enumerate(layers):
                arrays[f"{name}{i}_w"] = w.astype(np.float32)
                arrays[f"{name}{i}_b"] = b.astype(np.float32)
        np.savez_compressed(path, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path = DEFAULT_MODEL_PATH) -> PixelModel:
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(
                f"{path}: no pixel detector model; fit one with python -m sim_bridge.pixels.fit")
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}

        def layers(name: str) -> Layers:
            out, i = [], 0
            while f"{name}{i}_w" in data:
                out.append((data[f"{name}{i}_w"], data[f"{name}{i}_b"]))
                i += 1
            return out

        return cls(lut=data["lut"].astype(np.uint8), feat_mean=data["feat_mean"],
                   feat_std=data["feat_std"], object_mlp=layers("obj"),
                   person_mean=data["person_mean"], person_std=data["person_std"],
                   person_mlp=layers("per"), kp_convs=layers("kpc"),
                   kp_head=layers("kph"), meta=json.loads(str(data["meta"])))


def load_model(path: str | Path | None = None) -> PixelModel:
    """The pixel model at ``path`` (default: the shipped one), loaded once per process."""
    return _load_cached(str(Path(path or DEFAULT_MODEL_PATH).resolve()))


@lru_cache(maxsize=4)
def _load_cached(path: str) -> PixelModel:
    return PixelModel.load(path)
