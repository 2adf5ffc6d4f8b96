"""Stopping is bounded and, when slow, says where: the session close has a deadline, and a
process still alive some time after SIGINT dumps its threads' stacks to stderr."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import threading
import time

from peer.node import close_within
from peer.stop_request import StopRequest

from .procs import ROOT, child_env


class _Session:
    def __init__(self, release: threading.Event | None = None) -> None:
        self.release = release
        self.closed = threading.Event()

    def close(self) -> None:
        if self.release is not None:
            self.release.wait(10)
        self.closed.set()


def test_close_within_returns_once_the_session_closed():
    s = _Session()
    assert close_within(s, 2.0)
    assert s.closed.is_set()


def test_close_within_gives_up_on_a_close_that_hangs():
    release = threading.Event()
    s = _Session(release)
    t0 = time.monotonic()
    try:
        assert not close_within(s, 0.2)
        assert time.monotonic() - t0 < 5.0  # it did not wait for the close
        assert not s.closed.is_set()
    finally:
        release.set()
    assert s.closed.wait(5)


def _interrupted(code: str, timeout: float) -> tuple[int, str, str]:
    """Run ``code`` in a fresh interpreter, SIGINT it once it prints "ready"; its exit code,
    stdout and stderr (killed if it is not done within ``timeout`` s)."""
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=child_env(ROOT), cwd=str(ROOT))
    try:
        assert p.stdout.readline().strip() == "ready"
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=timeout)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate(timeout=10)
    return p.returncode, out, err


def test_a_stop_that_hangs_dumps_every_threads_stack():
    # A command that takes SIGINT as its stop request and then hangs in its clean-up.
    code = textwrap.dedent("""
        import time
        from swarm_cli.signals import stop_on_signals
        stop = stop_on_signals(dump_after_s=0.3)
        print("ready", flush=True)
        stop.wait(30)
        def stuck_in_cleanup():
            time.sleep(3)
        stuck_in_cleanup()
    """)
    _, _, err = _interrupted(code, timeout=30)
    assert "most recent call first" in err, err
    assert "stuck_in_cleanup" in err, err


def test_a_slow_stop_signal_still_ends_a_loop_blocked_in_the_inbox():
    # CPython 3.11's SimpleQueue.get(timeout) waits forever when a signal handler that ran
    # inside it outlived the timeout (peer/stop_request.py). The stop request wakes the inbox
    # as PeerNode.run registers it; here the handler is made slow on purpose, so the window
    # is hit.
    code = textwrap.dedent("""
        import time
        from peer.inbox import Inbox
        from swarm_cli.signals import stop_on_signals
        inbox = Inbox(10)
        def slow(_signum):
            t = time.monotonic()
            while time.monotonic() - t < 0.05:
                pass
        stop = stop_on_signals(slow, dump_after_s=None)
        stop.wake_with(inbox.wake)  # what PeerNode.run registers
        print("ready", flush=True)
        while not stop.is_set():
            inbox.take(0.01)
        print("stopped", flush=True)
    """)
    rc, out, err = _interrupted(code, timeout=20)
    assert rc == 0, err
    assert out.strip() == "stopped"


def test_a_stop_request_wakes_what_waits_once_set_and_at_once_if_already():
    stop = StopRequest()
    woken: list[str] = []
    stop.wake_with(lambda: woken.append("first"))
    assert woken == []
    stop.set()
    assert stop.is_set() and woken == ["first"]
    stop.wake_with(lambda: woken.append("late"))  # registered after the stop: woken at once
    assert woken == ["first", "late"]
