"""The model bank: every network a robot runs, with its configuration and provenance.

A bank holds the GCN and its per-frame head, the ego-GRU, one collective-GRU per robot count
n = 2..n_max, the 1D-CNN baseline and the constant-velocity baseline's settings. On disk it is
one ``torch.save`` of plain containers (dicts, lists, str, numbers, tensors) only, so loading
uses ``torch.load(weights_only=True)`` and never runs pickled code. A robot peer reads the same
weights as NumPy arrays from the ``.npz`` beside it (:mod:`swarm.bank_arrays`), without torch.
"""

from __future__ import annotations

import logging
import pickle
import warnings
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from swarm.bank_arrays import (  # noqa: F401  (re-exported: their historical home)
    BANK_FORMAT,
    BANK_VERSION,
    DEFAULT_WEIGHTS,
    ArrayBank,
    BankError,
    default_weights_path,
    detector_weights_path,
)
from swarm.baselines.cnn1d import CNN1DGRU
from swarm.baselines.cvm import CVMConfig
from swarm.config import BankConfig
from swarm.nn.gcn import GCN, GNNHead
from swarm.nn.numpy_forward import module_arrays
from swarm.nn.temporal import CollectiveGRU, EgoGRU

log = logging.getLogger(__name__)


class ModelBank(nn.Module):
    """All models of one robot. ``meta`` is JSON-like provenance (seed, data, metrics)."""

    def __init__(self, config: BankConfig | None = None, cvm: CVMConfig | None = None,
                 meta: dict[str, Any] | None = None) -> None:
        super().__init__()
        self.config = config or BankConfig()
        self.cvm = cvm or CVMConfig(fps=self.config.fps)
        self.meta: dict[str, Any] = dict(meta or {})
        c = self.config
        self.gcn = GCN(c.feat_dim, c.gcn_hidden_dim, c.embed_dim, c.gcn_dropout)
        self.gnn_head = GNNHead(c.embed_dim)
        self.ego = EgoGRU(c.gru_hidden_dim, c.horizon_frames, c.gru_layers, c.gru_dropout,
                          c.embed_dim)
        self.collective = nn.ModuleDict({
            str(n): CollectiveGRU(n, c.gru_hidden_dim, c.horizon_frames, c.gru_layers,
                                  c.gru_dropout, c.embed_dim)
            for n in c.robot_counts
        })
        self.cnn1d = CNN1DGRU(c.feat_dim, hidden_dim=c.cnn_hidden_dim)

    def collective_for(self, robots: int) -> CollectiveGRU:
        """The collective model for ``robots`` contributing robots (capped at n_max)."""
        if robots < 2:
            raise ValueError("collective models start at 2 robots")
        return self.collective[str(min(robots, self.config.n_max))]

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def arrays(self) -> dict[str, np.ndarray]:
        """The weights as float32 NumPy arrays, keyed as ``state_dict`` (what the runtime reads)."""
        return module_arrays(self)

    def to_arrays(self) -> ArrayBank:
        """The torch-free form a robot peer loads (:mod:`swarm.bank_arrays`)."""
        return ArrayBank.from_state(self.to_state())

    def to_state(self) -> dict[str, Any]:
        """Plain-container form: what :meth:`save` writes."""
        return {
            "format": BANK_FORMAT,
            "version": BANK_VERSION,
            "config": self.config.to_dict(),
            "cvm": asdict(self.cvm),
            "meta": self.meta,
            "state": {k: v.detach().clone() for k, v in self.state_dict().items()},
        }

    @classmethod
    def from_state(cls, d: dict[str, Any]) -> ModelBank:
        if d.get("format") != BANK_FORMAT:
            raise BankError(f"model bank format {d.get('format')!r}, expected {BANK_FORMAT}")
        bank = cls(BankConfig.from_dict(d["config"]), CVMConfig(**d["cvm"]), d.get("meta"))
        bank.load_state_dict(d["state"])
        bank.eval()
        return bank

    def save(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(self.to_state(), path)
        log.info("saved model bank to %s (%.2f MB)", path, path.stat().st_size / 1e6)

    @classmethod
    def load(cls, path: str | Path | None = None) -> ModelBank:
        """Load a bank; None loads the packaged default (swarm/weights/default.pt).

        ``weights_only=True`` refuses anything but tensors and plain containers.
        """
        path = default_weights_path() if path is None else Path(path)
        if not path.is_file():
            raise BankError(f"{path}: {'is a directory' if path.is_dir() else 'no such file'}")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # torch's pickle-protocol chatter
                d = torch.load(path, map_location="cpu", weights_only=True)
        except OSError as exc:
            raise BankError(f"{path}: cannot read it: {exc.strerror or exc}") from exc
        except pickle.UnpicklingError as exc:
            raise BankError(f"{path}: not a model bank file (not a torch file, or a pickle "
                            "holding more than tensors: refused, never run)") from exc
        except Exception as exc:  # not a torch file at all
            first = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else ""
            raise BankError(f"{path}: not a model bank file ({type(exc).__name__}"
                            f"{': ' + first if first else ''})") from exc
        if not isinstance(d, dict):
            raise BankError(f"{path}: not a model bank (holds a {type(d).__name__})")
        try:
            return cls.from_state(d)
        except BankError:
            raise
        except Exception as exc:  # missing keys, wrong shapes: a dict that is no bank
            raise BankError(f"{path}: not a usable model bank ({type(exc).__name__}: "
                            f"{str(exc).splitlines()[0][:200] if str(exc) else ''})") from exc
