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
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=child_env(ROOT), cwd=str(ROOT))
    try:
        assert p.stdout.readline().strip() == "ready"
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate(timeout=10)
    assert "most recent call first" in err, err
    assert "stuck_in_cleanup" in err, err


def test_a_slow_stop_signal_still_ends_a_loop_blocked_in_the_inbox():
    # CPython 3.11's SimpleQueue.get(timeout) waits forever when a signal handler that ran
    # inside it outlived the timeout (peer/inbox.py). The peer's handler wakes the inbox as
    # cmd_peer wires it; here the handler is made slow on purpose, so the window is hit.
    code = textwrap.dedent("""
        import time
        from peer.inbox import Inbox
        from swarm_cli.signals import stop_on_signals
        inbox = Inbox(10)
        def slow_then_wake(_signum):
            t = time.monotonic()
            while time.monotonic() - t < 0.05:
                pass
            inbox.wake()
        stop = stop_on_signals(slow_then_wake, dump_after_s=None)
        print("ready", flush=True)
        while not stop.is_set():
            inbox.take(0.01)
        print("stopped", flush=True)
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=child_env(ROOT), cwd=str(ROOT))
    try:
        assert p.stdout.readline().strip() == "ready"
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate(timeout=10)
    assert p.returncode == 0, err
    assert out.strip() == "stopped"
