"""The model bank as NumPy arrays: what a robot peer loads, without torch.

A peer's per-frame path is NumPy (:mod:`swarm.nn.numpy_forward`), so it needs the bank's
weights, not torch (about 175 MiB and over a second of start-up per process). This file format
is one ``.npz`` (``np.savez``) holding

- one float32 array per entry of the torch bank's ``state_dict`` (same names:
  ``gcn.conv1.weight``, ``ego.gru.weight_ih_l0``, ``collective.3.head.bias`` ...), and
- ``__bank__``: a uint8 array of UTF-8 JSON with ``format``, ``version``, ``config``, ``cvm``
  and ``meta``, as in the ``.pt``.

It is read with ``np.load(allow_pickle=False)``: nothing in it can run code. ``swarm train``
writes it beside the ``.pt``; ``swarm bank export IN.pt OUT.npz`` makes it from an existing
bank. Training and offline evaluation keep the torch :class:`swarm.bundle.ModelBank`.
"""

from __future__ import annotations

import json
import logging
import zipfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from swarm.config import BankConfig
from swarm.errors import InputError

log = logging.getLogger(__name__)

BANK_FORMAT = 1
BANK_VERSION = "swarm-bank/1"
DEFAULT_WEIGHTS = "default.pt"
META_KEY = "__bank__"


class BankError(InputError):
    """A weights file that cannot be used as a model bank (the message names the file)."""


@dataclass
class ArrayBank:
    """The bank's configuration, provenance and weights (float32 arrays keyed as the torch
    ``state_dict``). Duck-types :class:`swarm.bundle.ModelBank` for
    :class:`swarm.runtime.RobotPerception`: ``config``, ``meta``, ``arrays()``."""

    config: BankConfig
    cvm: dict[str, Any]
    meta: dict[str, Any]
    state: dict[str, np.ndarray] = field(repr=False)

    def arrays(self) -> dict[str, np.ndarray]:
        return self.state

    @classmethod
    def from_state(cls, d: dict[str, Any]) -> ArrayBank:
        """From :meth:`swarm.bundle.ModelBank.to_state` (tensors or arrays in ``state``)."""
        if d.get("format") != BANK_FORMAT:
            raise BankError(f"model bank format {d.get('format')!r}, expected {BANK_FORMAT}")
        state = {}
        for k, v in d["state"].items():
            if hasattr(v, "detach"):
                v = v.detach().cpu().numpy()
            state[k] = np.ascontiguousarray(v, dtype=np.float32)
        return cls(BankConfig.from_dict(d["config"]), dict(d["cvm"]), dict(d.get("meta") or {}),
                   state)

    def save(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        head = {"format": BANK_FORMAT, "version": BANK_VERSION,
                "config": self.config.to_dict(), "cvm": self.cvm, "meta": self.meta}
        blob = json.dumps(head, default=_json_scalar, sort_keys=True).encode()
        with path.open("wb") as f:  # a file object: np.savez would append ".npz" to a name
            np.savez(f, **{META_KEY: np.frombuffer(blob, np.uint8)}, **self.state)
        log.info("saved model bank arrays to %s (%.2f MB)", path, path.stat().st_size / 1e6)

    @classmethod
    def load(cls, path: str | Path) -> ArrayBank:
        path = Path(path)
        if not path.is_file():
            raise BankError(f"{path}: {'is a directory' if path.is_dir() else 'no such file'}")
        try:
            with np.load(path, allow_pickle=False) as z:
                if META_KEY not in z.files:
                    raise BankError(f"{path}: not a model bank (no {META_KEY} entry)")
                head = json.loads(bytes(z[META_KEY]).decode())
                state = {k: z[k] for k in z.files if k != META_KEY}
        except BankError:
            raise
        except OSError as exc:
            raise BankError(f"{path}: cannot read it: {exc.strerror or exc}") from exc
        except (ValueError, zipfile.BadZipFile, UnicodeDecodeError) as exc:
            # np.load's "pickled data" refusal and broken archives or JSON land here.
            raise BankError(f"{path}: not a model bank file ({type(exc).__name__}: "
                            f"{str(exc).splitlines()[0][:200] if str(exc) else ''})") from exc
        if not isinstance(head, dict):
            raise BankError(f"{path}: not a model bank ({META_KEY} holds no JSON object)")
        bad = [k for k, v in state.items()
               if v.dtype != np.float32 or not np.all(np.isfinite(v))]
        if bad:
            raise BankError(f"{path}: weights not finite float32: {', '.join(sorted(bad)[:5])}")
        try:
            bank = cls.from_state({**head, "state": state})
            check_arrays(bank)
        except BankError as exc:
            raise BankError(f"{path}: {exc}") from exc
        except (KeyError, TypeError, ValueError) as exc:
            raise BankError(f"{path}: not a usable model bank ({type(exc).__name__}: "
                            f"{str(exc).splitlines()[0][:200] if str(exc) else ''})") from exc
        return bank


def check_arrays(bank: ArrayBank) -> None:
    """The weights the runtime reads are there, with the shapes the config implies."""
    c, s = bank.config, bank.state
    want = {"gcn.conv1.weight": (c.feat_dim, c.gcn_hidden_dim),
            "gcn.conv2.weight": (c.gcn_hidden_dim, c.embed_dim),
            "gnn_head.linear.weight": (None, c.embed_dim),
            "ego.gru.weight_ih_l0": (3 * c.gru_hidden_dim, None),
            "ego.head.weight": (None, c.gru_hidden_dim)}
    for n in c.robot_counts:
        want[f"collective.{n}.gru.weight_ih_l0"] = (3 * c.gru_hidden_dim, None)
        want[f"collective.{n}.head.weight"] = (None, c.gru_hidden_dim)
    for key, shape in want.items():
        if key not in s:
            raise BankError(f"no {key} in the bank")
        got = s[key].shape
        if len(got) != len(shape) or any(w is not None and w != g for w, g in zip(shape, got,
                                                                                 strict=True)):
            raise BankError(f"{key} has shape {got}, the config implies {shape}")


def _json_scalar(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    raise TypeError(f"meta value of type {type(v).__name__} is not JSON")


def weights_dir() -> Path:
    return Path(str(resources.files("swarm") / "weights"))


def default_weights_path() -> Path:
    return weights_dir() / DEFAULT_WEIGHTS


def detector_weights_path(detector: str) -> tuple[Path, bool]:
    """The bank for a detector's output: ``swarm/weights/<detector>.pt`` when one was trained
    for it, else the default bank. Returns (path, True when it is the detector's own)."""
    if not detector or not detector.isidentifier():
        raise ValueError(f"detector name {detector!r} is not a plain identifier")
    own = default_weights_path().with_name(f"{detector}.pt")
    return (own, True) if own.exists() else (default_weights_path(), False)


def arrays_path(pt: Path) -> Path:
    """Where the arrays of the bank ``pt`` live: the same name with ``.npz``."""
    return pt.with_suffix(".npz")
