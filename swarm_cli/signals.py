"""SIGINT and SIGTERM as a stop request: the long-running commands (peer, sim, watch, router)
poll the returned event, finish their loop and close their Zenoh session cleanly.

A process that is still there ``dump_after_s`` after the first signal writes the stack of
every thread to stderr (``faulthandler``, from a C thread, so it works while Python is stuck
in a call into Zenoh): a stop that hangs says where, in the log a supervisor keeps, before
the supervisor's SIGKILL removes the evidence.
"""

from __future__ import annotations

import faulthandler
import signal
import sys
from collections.abc import Callable

from peer.stop_request import StopRequest

# Supervisors (peer.launch.Child.stop) wait 5 s after SIGINT before SIGKILL.
DUMP_AFTER_S = 3.0


def stop_on_signals(on_signal: Callable[[int], None] | None = None,
                    dump_after_s: float | None = DUMP_AFTER_S) -> StopRequest:
    """A stop request set by SIGINT or SIGTERM (``on_signal(signum)`` runs first, e.g. to
    log); what blocks waiting for work registers its waker with it (peer/stop_request.py)."""
    stop = StopRequest()

    def _stop(signum: int, _frame: object) -> None:
        if on_signal is not None:
            on_signal(signum)
        if not stop.is_set() and dump_after_s is not None:
            faulthandler.dump_traceback_later(dump_after_s, exit=False, file=sys.stderr)
        stop.set()

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    return stop
