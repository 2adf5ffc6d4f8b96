"""A stop request that also wakes what waits for work.

A loop that blocks on a queue (the peer's inbox) must be woken when the stop comes, not only
find the flag at its next turn: CPython 3.11's ``queue.SimpleQueue.get(timeout=...)``, when a
signal handler runs inside it and outlives the timeout, waits again with a negative timeout,
which means forever (``threading.Lock.acquire`` checks for this, the queue does not). A peer
whose SIGINT landed in that window slept until its supervisor's SIGKILL once the fleet had
gone quiet. So whoever blocks registers how to be woken, and ``set()`` calls it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable


class StopRequest(threading.Event):
    """A ``threading.Event`` whose ``set()`` also calls every registered waker."""

    def __init__(self) -> None:
        super().__init__()
        self._wakers: list[Callable[[], None]] = []

    def wake_with(self, waker: Callable[[], None]) -> None:
        """Call ``waker`` when the stop is set (at once if it already is)."""
        self._wakers.append(waker)
        if self.is_set():
            waker()

    def set(self) -> None:
        super().set()
        for waker in list(self._wakers):
            waker()
