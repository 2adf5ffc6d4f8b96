"""The key-only checks on another robot's sample, in Zenoh's callback thread: a flood is shed
there, before it is copied, queued, decoded or seen by the loop.

From the key alone (``robot/<robot>/<kind>[/<human>]``): our own robot id from elsewhere
(``spoof``: a clone or a forger), a robot holding no liveliness token (``unknown_robot``),
and what is beyond the sender's budget (``flood``, ``unannounced``: peer/budget.py). Keys
outside the contract pass: the loop counts them (``key``) with the rest of the decoding.

The node calls :meth:`KeyFilter.admit` from Zenoh's threads (a lock keeps the counts and the
token buckets exact if several deliver at once); the loop only reads the counts (a dict copy
is atomic under the GIL) and writes the tables the checks read (announcements, membership),
by whole-value assignments.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from codec import CodecError, parse_key
from peer import guard as G
from peer.budget import SenderBudget
from peer.drops import DropInjector

log = logging.getLogger(__name__)

KINDS = frozenset({"embedding", "vote", "seen"})
LOST = "lost"  # the injected loss took it (peer/drops.py counts it, not the guard)


class KeyFilter:
    def __init__(self, me: str, fleet: str, *, is_alive: Callable[[str], bool],
                 budget: SenderBudget, on_spoof: Callable[[], None] | None = None,
                 log_rate_per_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.me = me
        self.fleet = fleet
        self.is_alive = is_alive
        self.budget = budget
        self.on_spoof = on_spoof
        self.counts: dict[str, int] = {}
        self._lock = threading.Lock()
        self._rl = G.RateLimitedLog(log, log_rate_per_s, clock)

    def admit(self, key: str, drops: DropInjector | None = None) -> bool:
        """False when the sample is shed (and counted); True: on to the loop. ``drops``: the
        injected loss, drawn first, where a lossy link would lose the message."""
        try:
            parsed = parse_key(key)
        except CodecError:
            return True
        if parsed.kind not in KINDS or parsed.fleet != self.fleet:
            return True
        return self.check(parsed.kind, parsed.robot, parsed.human, key, drops) is None

    def check(self, kind: str, robot: str, human: int | None, key: str,
              drops: DropInjector | None = None) -> str | None:
        """The reason ``robot``'s ``kind`` message on ``key`` is shed (counted), "lost" when
        ``drops`` drew it (counted there), or None."""
        if drops is not None and drops.drop(kind):
            return LOST
        with self._lock:
            if robot == self.me:
                # Our subscribers take remote samples only: someone else on our keys.
                reason, detail = G.SPOOF, f"remote sample on our own key {key}"
            elif not self.is_alive(robot):
                reason, detail = G.UNKNOWN_ROBOT, f"robot {robot!r} holds no liveliness token"
            else:
                shed = self.budget.pre(kind, robot, human)
                if shed is None:
                    return None
                reason, detail = shed, f"{robot} on {key}: beyond what it announced"
            self.counts[reason] = self.counts.get(reason, 0) + 1
            level = logging.WARNING if reason in (G.SPOOF, G.FLOOD, G.UNANNOUNCED) \
                else logging.DEBUG
            self._rl.log(level, reason, "%s: shed %s message: %s (%s)", self.me, kind, reason,
                         detail)
        if reason == G.SPOOF and self.on_spoof is not None:
            self.on_spoof()
        return reason

    def snapshot(self) -> dict[str, int]:
        return self.counts.copy()
