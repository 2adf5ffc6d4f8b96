"""Configuration of a model bank: sizes, window, horizon, consensus weights."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from swarm.consensus import DEFAULT_W_C, DEFAULT_W_V
from swarm.extractors import get_extractor
from swarm.graph import EDGE_DECAY_M
from swarm.window import WindowConfig


@dataclass(frozen=True)
class BankConfig:
    # Node features: a name registered in swarm.features; feat_dim must match its output.
    extractor: str = "relational"
    feat_dim: int = 63
    edge_decay_m: float = EDGE_DECAY_M
    gcn_hidden_dim: int = 128
    # The paper's embedding size; the GRU inputs (162 / 290) follow from it.
    embed_dim: int = 128
    gcn_dropout: float = 0.1
    gru_hidden_dim: int = 128
    gru_layers: int = 1
    gru_dropout: float = 0.2
    # Frames forecast beyond t (the paper's [1, n]); at 10 fps, 10 frames is one second.
    horizon_frames: int = 10
    window_s: float = 2.0
    frames: int = 10
    fps: float = 10.0
    # Largest robot count with its own collective model; more robots share the n_max model.
    n_max: int = 4
    w_v: float = DEFAULT_W_V
    w_c: float = DEFAULT_W_C
    cnn_hidden_dim: int = 64

    def __post_init__(self) -> None:
        dim = get_extractor(self.extractor).dim
        if dim != self.feat_dim:
            raise ValueError(f"extractor {self.extractor!r} gives {dim} features, "
                             f"feat_dim is {self.feat_dim}")
        for name in ("gcn_hidden_dim", "embed_dim", "gru_hidden_dim", "gru_layers",
                     "cnn_hidden_dim"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1")
        for name in ("gcn_dropout", "gru_dropout"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"{name} must be in [0, 1)")
        if self.horizon_frames < 0:
            raise ValueError("horizon_frames must be >= 0")
        if self.n_max < 2:
            raise ValueError("n_max must be >= 2 (one collective model at least)")
        if self.edge_decay_m <= 0:
            raise ValueError("edge_decay_m must be positive")
        if self.w_v < 0 or self.w_c < 0 or self.w_v + self.w_c <= 0:
            raise ValueError("consensus weights must be non-negative, not both zero")
        WindowConfig(self.window_s, self.frames, self.fps)  # validates the window

    @property
    def window(self) -> WindowConfig:
        return WindowConfig(self.window_s, self.frames, self.fps)

    @property
    def robot_counts(self) -> list[int]:
        """Robot counts n with a collective model: 2..n_max."""
        return list(range(2, self.n_max + 1))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> BankConfig:
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})
