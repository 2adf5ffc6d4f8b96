"""Real processes for the peer tests: spawn ``swarm peer`` / ``swarm sim`` on loopback, read
their JSON events, wait on conditions with deadlines, always clean up by pid.

Network rule: every endpoint is tcp/127.0.0.1:<port>, multicast scouting is off.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable
LOOP = "127.0.0.1"


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOP, 0))
        return int(s.getsockname()[1])


def endpoint(port: int) -> str:
    return f"tcp/{LOOP}:{port}"


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


class Proc:
    """One child process whose stdout carries JSON events (one per line)."""

    def __init__(self, name: str, argv: list[str], log_dir: Path) -> None:
        self.name = name
        self.argv = argv
        self.err_path = log_dir / f"{name}-{int(time.time() * 1000)}.err"
        self._err = open(self.err_path, "wb")  # noqa: SIM115 - closed in close()
        self.p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=self._err, text=True,
                                  env=child_env(), cwd=str(ROOT))
        self.pid = self.p.pid
        self.events: list[dict[str, Any]] = []
        self.lines: list[str] = []
        self.cv = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.p.stdout is not None
        for line in self.p.stdout:
            line = line.rstrip("\n")
            try:
                ev = json.loads(line)
            except ValueError:
                ev = None
            with self.cv:
                self.lines.append(line)
                if isinstance(ev, dict):
                    ev["_rx"] = time.time()
                    self.events.append(ev)
                self.cv.notify_all()
        with self.cv:
            self.cv.notify_all()

    def wait_for(self, pred: Callable[[list[dict[str, Any]]], Any], timeout: float) -> Any:
        """Wait until pred(events) is truthy (returns it) or raise TimeoutError."""
        deadline = time.monotonic() + timeout
        with self.cv:
            while True:
                got = pred(self.events)
                if got:
                    return got
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"{self.name}: condition not met in {timeout}s; "
                                       f"stderr tail: {self.stderr_tail()}")
                if self.p.poll() is not None and not self._reader.is_alive():
                    raise RuntimeError(f"{self.name} exited {self.p.returncode}: "
                                       f"{self.stderr_tail()}")
                self.cv.wait(min(left, 0.2))

    def kind(self, event: str) -> list[dict[str, Any]]:
        with self.cv:
            return [e for e in self.events if e.get("event") == event]

    def stderr_tail(self, n: int = 1500) -> str:
        try:
            return self.err_path.read_text(errors="replace")[-n:]
        except OSError:
            return ""

    def signal(self, sig: int) -> None:
        if self.p.poll() is None:
            os.kill(self.pid, sig)

    def close(self, timeout: float = 5.0) -> int | None:
        """Stop this process (SIGINT, then SIGKILL after ``timeout``); returns its exit code."""
        if self.p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGINT)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(self.pid, signal.SIGKILL)
                self.p.wait(5)
        self._reader.join(2)
        self._err.close()
        return self.p.returncode


def peer_argv(robot: str, *, listen: str, connect: str | None = None, weights: str | None = None,
              extra: list[str] | None = None) -> list[str]:
    argv = [PY, "-m", "swarm_cli.main", "peer", "--robot", robot, "--log-json",
            "--no-multicast-scouting", "--listen", listen, "--summary-every", "0"]
    if connect:
        argv += ["--connect", connect]
    if weights:
        argv += ["--weights", weights]
    return argv + list(extra or [])


def open_session(connect: str) -> Any:
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(False))
    conf.insert_json5("listen/endpoints", json.dumps([endpoint(0)]))
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    return zenoh.open(conf)


def alive_robots(session: Any, fleet: str = "default") -> list[str]:
    return sorted(str(r.ok.key_expr).rsplit("/", 1)[-1]
                  for r in session.liveliness().get(f"swarm/{fleet}/alive/*", timeout=2.0)
                  if r.ok is not None)


def poll_until(fn: Callable[[], Any], timeout: float, every: float = 0.1) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        got = fn()
        if got:
            return got
        if time.monotonic() >= deadline:
            raise TimeoutError(f"condition not met within {timeout}s (last: {got!r})")
        time.sleep(every)


class FramePublisher:
    """The test process as the sim: publishes a list of frames per robot at ``rate_hz``."""

    def __init__(self, session: Any, frames: list[dict[str, Any]], rate_hz: float = 10.0,
                 fleet: str = "default", on_frame: Callable[[int], None] | None = None) -> None:
        from codec import frame_key

        self.session = session
        self.frames = frames
        self.period = 1.0 / rate_hz
        self.keys = {r: frame_key(fleet, r) for fr in frames for r in fr}
        self.stop = threading.Event()
        self.done = threading.Event()
        self.sent = 0
        self.on_frame = on_frame
        self.thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> FramePublisher:
        self.thread.start()
        return self

    def _run(self) -> None:
        from codec import encode
        from sim_bridge.bridge import put_with_source

        pubs = {r: self.session.declare_publisher(k, express=True) for r, k in self.keys.items()}
        t0 = time.monotonic()
        try:
            for i, fr in enumerate(self.frames):
                delay = t0 + i * self.period - time.monotonic()
                if delay > 0 and self.stop.wait(delay):
                    break
                if self.on_frame is not None:
                    self.on_frame(i)
                now = time.time()
                for r, msg in fr.items():
                    # With source info, as the sim: the peers follow this frame source.
                    put_with_source(pubs[r], msg if isinstance(msg, bytes) else
                                    encode(dataclasses.replace(msg, ts=now)), i)
                self.sent += 1
        finally:
            for p in pubs.values():
                with contextlib.suppress(Exception):
                    p.undeclare()
            self.done.set()

    def join(self, timeout: float) -> None:
        self.done.wait(timeout)
        self.stop.set()
        self.thread.join(2)
