"""SIGINT and SIGTERM as a stop request: the long-running commands (peer, sim, watch) poll the
returned event, finish their loop and close their Zenoh session cleanly."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable


def stop_on_signals(on_signal: Callable[[int], None] | None = None) -> threading.Event:
    """An event set by SIGINT or SIGTERM (``on_signal(signum)`` runs first, e.g. to log)."""
    stop = threading.Event()

    def _stop(signum: int, _frame: object) -> None:
        if on_signal is not None:
            on_signal(signum)
        stop.set()

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    return stop
