r"""Which past frames an observation window holds.

A window of ``window_s`` seconds sampled at ``frames`` frames, at ``fps``, takes every
:math:`s`-th frame back from the current frame :math:`t`:

.. math::
    s = \max\big(1, \mathrm{round}(\texttt{window\_s} \cdot \texttt{fps} / \texttt{frames})\big),
    \qquad \text{offsets} = \big(-(F-1)s, \dots, -s, 0\big).

The default (2 s, 10 frames, 10 fps) gives stride 2: t-18, t-16, ..., t. Frames before the start
of the stream, or in which the robot did not see the human, enter the models as zeros.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WindowConfig:
    window_s: float = 2.0
    frames: int = 10
    fps: float = 10.0

    def __post_init__(self) -> None:
        if self.frames < 1:
            raise ValueError(f"frames must be >= 1, got {self.frames}")
        if not (self.window_s > 0 and math.isfinite(self.window_s)):
            raise ValueError(f"window_s must be positive, got {self.window_s}")
        if not (self.fps > 0 and math.isfinite(self.fps)):
            raise ValueError(f"fps must be positive, got {self.fps}")

    @property
    def stride(self) -> int:
        """Frames between two window samples (round half up)."""
        return max(1, math.floor(self.window_s * self.fps / self.frames + 0.5))

    @property
    def offsets(self) -> np.ndarray:
        """(frames,) int64 non-positive offsets, oldest first, last = 0."""
        return -self.stride * np.arange(self.frames - 1, -1, -1, dtype=np.int64)

    @property
    def span(self) -> int:
        """How many past frames (besides t) a window reaches back."""
        return int(-self.offsets[0])
