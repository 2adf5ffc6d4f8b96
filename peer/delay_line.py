"""An emulated slow link: the other robots' messages are held for a fixed time before the
robot handles them (``swarm peer --delay-ms``, ``swarm demo --delay-ms``).

Like the Bernoulli drop (peer/drops.py), it stands in for the network a test bench does not
have: a loaded Wi-Fi, a VPN between sites, a host too busy to read its sockets. It sits after
the key-only checks of Zenoh's callback (a slow link does not change what is admitted) and
before everything else, own frames and liveliness excepted (a robot's camera is on board,
and Zenoh keeps liveliness itself). Items leave in arrival order, each ``delay_s`` after it
came; at most ``max_items`` wait, beyond that the newest are shed and counted.
"""

from __future__ import annotations

from collections import deque
from typing import Any

MAX_DELAY_MS = 10_000.0


def check_delay_ms(ms: float) -> float:
    """``--delay-ms`` as a float within [0, MAX_DELAY_MS] (0: no delay line), else a
    ValueError naming the flag."""
    if not 0.0 <= float(ms) <= MAX_DELAY_MS:
        raise ValueError(f"--delay-ms must be within [0, {MAX_DELAY_MS:g}], got {ms}")
    return float(ms)


class DelayLine:
    def __init__(self, delay_s: float, max_items: int) -> None:
        if check_delay_ms(delay_s * 1000.0) == 0.0:
            raise ValueError("a delay line needs a delay > 0")
        if max_items < 1:
            raise ValueError(f"max_items must be >= 1, got {max_items}")
        self.delay_s = delay_s
        self.max_items = max_items
        self._q: deque[tuple[float, Any]] = deque()  # (due, item), due non-decreasing

    def __len__(self) -> int:
        return len(self._q)

    def push(self, items: list[Any], now: float) -> int:
        """Items that came at ``now``; returns how many were shed (the line was full)."""
        room = max(0, self.max_items - len(self._q))
        due = now + self.delay_s
        self._q.extend((due, it) for it in items[:room])
        return len(items) - min(room, len(items))

    def pop_due(self, now: float) -> list[Any]:
        """The items whose time has come, oldest first."""
        out = []
        while self._q and self._q[0][0] <= now:
            out.append(self._q.popleft()[1])
        return out

    def next_due(self) -> float | None:
        return self._q[0][0] if self._q else None
