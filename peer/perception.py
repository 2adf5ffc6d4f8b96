"""What the peer needs of the perception core, and the adapter onto swarm.runtime.

The engine talks to a :class:`Perception`: ``embed`` one frame (a 128-d embedding per seen
human), ``decide`` one human of one frame from the embeddings the other robots delivered for
it (ego when none arrived, else collective-(1+k); None when this robot does not see the
human), ``record`` embeddings that arrived after the decision (they still enter later
windows), ``reset`` on a new episode. Tests plug in small fakes; production uses
:class:`RuntimePerception` over ``swarm.runtime.RobotPerception``.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from swarm.observation import FrameObservation

log = logging.getLogger(__name__)

# More peers delivering than n_max - 1: the n_max - 1 best by visibility x confidence enter
# the collective input (measured against averaging them all: docs/models.md, swarm eval crowd).
PEER_RULE = "best"


@dataclass(frozen=True)
class OwnEmbedding:
    human: int
    emb: np.ndarray  # (128,) float32
    vis: float


@dataclass(frozen=True)
class OwnVote:
    human: int
    pred: int
    conf: float
    vis: float
    mode: str  # "ego" | "collective-<n>"
    probs: np.ndarray  # (4,) float32, sums to 1


class Perception(Protocol):
    def embed(self, obs: FrameObservation) -> dict[int, OwnEmbedding]: ...

    def decide(self, frame: int, human: int, others: dict[str, np.ndarray],
               scores: dict[str, float] | None = None) -> OwnVote | None:
        """``scores``: each peer's visibility x confidence, which rank them when more
        deliver than the largest collective model takes."""
        ...

    def record(self, frame: int, human: int, others: dict[str, np.ndarray]) -> None: ...

    def rename(self, renames: Mapping[int, int]) -> None: ...

    def reset(self) -> None: ...

    def versions(self) -> dict[str, Any]: ...


class RuntimePerception:
    """:class:`Perception` over ``swarm.runtime.RobotPerception`` and a model bank file."""

    def __init__(self, robot: str, weights: str | None = None, torch_threads: int = 1,
                 detector: str = "geometric") -> None:
        from swarm.bank_arrays import BANK_VERSION, arrays_path, detector_weights_path
        from swarm.detector_spec import detector_kind
        from swarm.runtime import RobotPerception

        # "onnx:MODEL.onnx" picks the onnx bank: one bank per kind of detections.
        kind = detector_kind(detector)

        # An explicit bank wins; else the bank trained for the detector that feeds this robot
        # (swarm/weights/<detector>.pt), falling back to default.pt (geometric detections).
        # Of a packaged bank the peer reads the .npz arrays beside the .pt: no torch.
        own = True
        if weights:
            path = Path(weights)
        else:
            path, own = detector_weights_path(kind)
            if not own and kind != "geometric":
                log.warning("%s: no bank trained for the %s detector at %s; using %s "
                            "(trained on geometric detections)", robot, kind,
                            path.with_name(f"{kind}.pt"), path.name)
            if arrays_path(path).is_file():
                path = arrays_path(path)
        self.bank = load_runtime_bank(path)
        if path.suffix != ".npz":  # torch came with the .pt: keep it to the threads asked
            import torch

            torch.set_num_threads(max(1, int(torch_threads)))
        self.rp = RobotPerception(self.bank, robot, PEER_RULE)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
        meta = self.bank.meta if isinstance(self.bank.meta, dict) else {}
        self._versions: dict[str, Any] = {
            "bank": BANK_VERSION,
            "weights": path.name,
            "detector": detector,
            # Whether the bank was picked for that detector (False: the default-bank fallback;
            # an explicit --weights counts as chosen for it).
            "detector_bank": own or kind == "geometric",
            "sha256": digest,
            "n_max": int(self.bank.config.n_max),
            "extractor": self.bank.config.extractor,
            "collective": [f"collective-{n}" for n in self.bank.config.robot_counts],
            **{k: meta[k] for k in ("version", "seed", "created", "git") if k in meta},
        }

    def embed(self, obs: FrameObservation) -> dict[int, OwnEmbedding]:
        return {h: OwnEmbedding(h, hf.embedding, float(hf.visibility))
                for h, hf in self.rp.embed(obs).items()}

    def decide(self, frame: int, human: int, others: dict[str, np.ndarray],
               scores: dict[str, float] | None = None) -> OwnVote | None:
        v = self.rp.decide(human, frame, others, scores)
        if v is None:
            return None
        return OwnVote(human, int(v.pred), float(v.conf), float(v.vis), v.mode,
                       np.asarray(v.probs, dtype=np.float32))

    def record(self, frame: int, human: int, others: dict[str, np.ndarray]) -> None:
        self.rp.record_peers(human, frame, others)

    def rename(self, renames: Mapping[int, int]) -> None:
        self.rp.rename(renames)

    def reset(self) -> None:
        self.rp.reset()

    def versions(self) -> dict[str, Any]:
        return dict(self._versions)


def load_runtime_bank(path: str | Path) -> Any:
    """The bank a robot runs: an ``.npz`` read with NumPy only; a ``.pt`` given explicitly
    goes through torch (it is imported for it; ``swarm bank export`` avoids that)."""
    path = Path(path)
    if path.suffix == ".npz":
        from swarm.bank_arrays import ArrayBank

        return ArrayBank.load(path)
    from swarm.bundle import ModelBank  # torch: only for a bank that exists as .pt alone

    log.info("%s: a torch bank: loading torch for it (swarm bank export makes an .npz)", path)
    return ModelBank.load(path)
