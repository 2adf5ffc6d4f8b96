"""What Zenoh's callback threads hand the peer's loop: one queue, taken in batches.

Callbacks only put; the loop blocks for the first item and then takes everything already
waiting, without blocking again, and sorts it: *control* items (own frames, liveliness,
clash replies, ROS 2 samples) before *data* (the other robots' seen, embeddings, votes), each
in arrival order. So a flood on the data keys cannot delay a frame or a membership change by
more than the time it takes to move the waiting items out of the queue, and own frames that
waited together arrive together (peer/freshness.py keeps the newest). At 16 robots a frame
brings some 50 samples: one wake-up takes them all.

``queue.SimpleQueue`` is the whole mechanism: its put, get and qsize are C calls that never
block a callback.

A stop must ``wake()`` a ``take`` in progress: a signal can leave the queue's timed get
waiting forever (peer/stop_request.py; found in CI: the peers' stack dumps, both in
``take``).
"""

from __future__ import annotations

import queue
from typing import Any

DATA = "data"
WAKE = "wake"


class Inbox:
    def __init__(self, max_data: int) -> None:
        # Data items waiting at most (a flood beyond it is shed in the callback, counted).
        self.max_data = max_data
        self._q: queue.SimpleQueue[tuple[Any, ...]] = queue.SimpleQueue()

    def put(self, item: tuple[Any, ...]) -> None:
        """A control item: always taken."""
        self._q.put(item)

    def wake(self) -> None:
        """A control item that carries nothing: ``take`` returns at once."""
        self._q.put((WAKE, None, None))

    def put_data(self, item: tuple[Any, ...]) -> bool:
        """A data item (its first field DATA); False when the queue is full (shed)."""
        if self._q.qsize() >= self.max_data:
            return False
        self._q.put(item)
        return True

    def take(self, timeout: float) -> tuple[list[tuple[Any, ...]], list[tuple[Any, ...]]]:
        """(control, data) items waiting now, after blocking up to ``timeout`` s for the
        first; two empty lists when nothing came."""
        try:
            items = [self._q.get(timeout=timeout) if timeout > 0 else self._q.get_nowait()]
        except queue.Empty:
            return [], []
        # What is waiting now, not what keeps coming: a steady flood cannot hold the loop here.
        for _ in range(self._q.qsize()):
            try:
                items.append(self._q.get_nowait())
            except queue.Empty:
                break
        return ([it for it in items if it[0] != DATA], [it for it in items if it[0] == DATA])
