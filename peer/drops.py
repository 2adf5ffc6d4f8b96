"""Injected packet loss: each incoming message from another robot is dropped with probability P.

The draw is a seeded Bernoulli from a numpy Generator whose seed mixes ``--seed`` with the
robot id (a stable CRC, not Python's salted ``hash``), so two robots of one run drop
independently and a rerun with the same seed and the same arrival order drops the same
messages.
"""

from __future__ import annotations

import threading
import zlib
from collections import Counter

import numpy as np


def robot_seed(seed: int, robot: str) -> list[int]:
    """The SeedSequence entropy for ``robot``: the run seed and a stable hash of the id."""
    return [int(seed), zlib.crc32(robot.encode("utf-8"))]


class DropInjector:
    def __init__(self, p: float, seed: int, robot: str) -> None:
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"drop probability must be within [0, 1], got {p}")
        self.p = float(p)
        self.rng = np.random.default_rng(robot_seed(seed, robot))
        self.by_kind: Counter[str] = Counter()
        self.seen = 0
        # The node draws in Zenoh's callback threads, several of which may deliver at once.
        self._lock = threading.Lock()

    def drop(self, kind: str) -> bool:
        """One draw for one incoming message of ``kind``; True means: discard it."""
        with self._lock:
            self.seen += 1
            if self.p <= 0.0:
                return False
            if self.rng.random() < self.p:
                self.by_kind[kind] += 1
                return True
            return False

    @property
    def total(self) -> int:
        return sum(self.by_kind.values())

    def as_dict(self) -> dict[str, int]:
        return dict(sorted(self.by_kind.items()))
