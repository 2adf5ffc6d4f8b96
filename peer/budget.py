"""What another robot may send us, from what it announced: the per-sender, per-frame budget.

A robot announces in its ``seen`` message (docs/wire.md) the humans it sees in a frame; for
each of them it then sends one embedding and one vote. Anything beyond that is not what a
working robot sends, whoever it comes from (a flood under its keys, a bug, a second process
with its id), and is shed before it costs decoding or model time:

* **before decoding**, from the key alone (robot, kind, human): an embedding or vote about a
  human the sender did not announce in its recent frames draws from a small per-sender
  allowance for new humans (a human coming into view whose ``seen`` was lost); beyond it the
  message is ``unannounced``. Announced humans and ``seen`` messages draw from a per-sender
  rate of a few times what the announcements imply; beyond it the message is ``flood``.
* **after decoding**, per frame: once the sender's ``seen`` of that frame is in, only the
  humans it names pass (else ``unannounced``; what was admitted before the ``seen`` came is
  taken back, see FrameGather.restrict); without it, at most as many humans as it announced
  last time plus a small slack per kind (else ``flood``).

Token buckets refill continuously; nothing here allocates per message beyond bounded tables
keyed by live robots and recent frames.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from peer.guard import FLOOD, UNANNOUNCED

SEEN_KIND = "seen"

FRAME_HZ = 10.0  # the shared frame clock of the contract
SLACK_HUMANS = 2  # humans per frame and kind beyond the last announcement (no `seen` yet)
RATE_FACTOR = 3.0  # per-sender rate allowed, in multiples of what its announcements imply
BURST_S = 1.0  # bucket depth, seconds of the allowed rate (a sender's own backlog after a stall)
RECENT_FRAMES = 5  # announcements that count as "recent" for the key-only check
KEEP_FRAMES = 64  # frames of announcements and counts kept per sender


@dataclass
class Bucket:
    rate: float  # tokens per second
    depth: float
    tokens: float
    t: float

    def take(self, now: float, rate: float) -> bool:
        self.rate = rate
        self.depth = max(1.0, rate * BURST_S)
        self.tokens = min(self.depth, self.tokens + (now - self.t) * self.rate)
        self.t = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


class SenderBudget:
    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self._announced: dict[str, dict[int, frozenset[int]]] = {}  # robot -> frame -> humans
        self._recent: dict[str, frozenset[int]] = {}  # robot -> union of recent announcements
        self._last_n: dict[str, int] = {}  # robot -> size of its latest announcement
        self._admitted: dict[tuple[str, int, str], set[int]] = {}  # (robot, frame, kind)
        self._buckets: dict[tuple[str, str], Bucket] = {}

    # -- before decoding ---------------------------------------------------------------------
    def pre(self, kind: str, robot: str, human: int | None) -> str | None:
        """Key-only check; the reason when the message is shed, else None."""
        now = self.clock()
        n = max(1, self._last_n.get(robot, 1))
        if kind == SEEN_KIND:
            return None if self._take(robot, "seen", now, RATE_FACTOR * FRAME_HZ) else FLOOD
        if human is not None and human in self._recent.get(robot, ()):
            return None if self._take(robot, "known", now,
                                      RATE_FACTOR * FRAME_HZ * n) else FLOOD
        # New humans: a human coming into view while its `seen` was lost, or a tool that
        # never announces (up to SLACK_HUMANS + 1 humans a frame).
        rate = RATE_FACTOR * FRAME_HZ * (SLACK_HUMANS + 1)
        return None if self._take(robot, "new", now, rate) else UNANNOUNCED

    def _take(self, robot: str, what: str, now: float, rate: float) -> bool:
        b = self._buckets.get((robot, what))
        if b is None:
            b = self._buckets[(robot, what)] = Bucket(rate, rate * BURST_S, rate * BURST_S, now)
        return b.take(now, rate)

    # -- after decoding ----------------------------------------------------------------------
    def announce(self, robot: str, frame: int, humans: frozenset[int]) -> None:
        """The sender's admitted ``seen`` of ``frame``."""
        by_frame = self._announced.setdefault(robot, {})
        by_frame[frame] = humans
        if len(by_frame) > KEEP_FRAMES:
            for f in sorted(by_frame)[: len(by_frame) - KEEP_FRAMES]:
                del by_frame[f]
        newest = sorted(by_frame)[-RECENT_FRAMES:]
        self._recent[robot] = frozenset().union(*(by_frame[f] for f in newest))
        self._last_n[robot] = len(by_frame[newest[-1]])
        for kind in ("embedding", "vote"):
            got = self._admitted.get((robot, frame, kind))
            if got is not None:
                got.intersection_update(humans)

    def admit(self, kind: str, robot: str, frame: int, human: int) -> str | None:
        """Per-frame check of a decoded embedding or vote; the reason when shed, else None."""
        announced = self._announced.get(robot, {}).get(frame)
        if announced is not None:
            return None if human in announced else UNANNOUNCED
        got = self._admitted.setdefault((robot, frame, kind), set())
        if human not in got and len(got) >= self._last_n.get(robot, 1) + SLACK_HUMANS:
            return FLOOD
        got.add(human)
        if len(self._admitted) > 4 * KEEP_FRAMES:
            for k in sorted(self._admitted, key=lambda k: k[1])[: len(self._admitted) // 2]:
                del self._admitted[k]
        return None

    def forget(self, robot: str) -> None:
        """A robot left: drop its tables (they are keyed by live robots only)."""
        self._announced.pop(robot, None)
        self._recent.pop(robot, None)
        self._last_n.pop(robot, None)
        # (list(): the callback thread may add buckets meanwhile, peer/prefilter.py)
        for k in [k for k in list(self._buckets) if k[0] == robot]:
            self._buckets.pop(k, None)
        for k in [k for k in self._admitted if k[0] == robot]:
            del self._admitted[k]

    def reset(self) -> None:
        """A new episode: frame indices start over."""
        self._announced.clear()
        self._admitted.clear()
