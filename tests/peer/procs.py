"""Real processes for the peer tests: spawn ``swarm peer`` / ``swarm sim`` on loopback, read
their JSON events, wait on conditions with deadlines, always clean up by pid.

The supervisor is the library's (peer.launch.Child) and the frames are paced as the sim paces
them (sim_bridge.bridge.paced_frames); this module only holds what tests add to them.
Network rule: every endpoint is tcp/127.0.0.1:<port>, multicast scouting is off.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from peer.launch import LOOP, Child, child_env, free_port, loop_endpoint
from peer.zenoh_args import DATA_QUEUE_KEY, DEFAULT_DATA_QUEUE

ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable
__all__ = ["LOOP", "PY", "ROOT", "Child", "FramePublisher", "alive_robots", "child_env",
           "endpoint", "free_port", "open_session", "peer_argv", "poll_until", "spawn"]


def endpoint(port: int) -> str:
    return loop_endpoint(port)


def spawn(name: str, argv: list[str], log_dir: Path) -> Child:
    """One child whose stdout carries JSON events, each stamped ``_rx`` when read; its stderr
    goes to a file of its own under ``log_dir``. Stop it with ``stop()``."""
    return Child(name, argv, None, log_dir, env=child_env(ROOT), cwd=ROOT, unique_log=True,
                 stamp_rx=True)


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
    # As the sim: room in the send queue for a burst of frames (peer/zenoh_args.py,
    # DEFAULT_DATA_QUEUE), or Zenoh drops some on a busy host.
    conf.insert_json5(DATA_QUEUE_KEY, json.dumps(DEFAULT_DATA_QUEUE))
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
        self.rate_hz = rate_hz
        self.keys = {r: frame_key(fleet, r) for fr in frames for r in fr}
        self.stop = threading.Event()
        self.done = threading.Event()
        self.sent = 0
        # Frame index -> wall time it went out: a test can ask about frames, not about when
        # a (possibly busy) peer got round to logging them.
        self.sent_at: dict[int, float] = {}
        self.on_frame = on_frame
        self.thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> FramePublisher:
        self.thread.start()
        return self

    def _run(self) -> None:
        from codec import encode
        from sim_bridge.bridge import paced_frames, put_with_source

        pubs = {r: self.session.declare_publisher(k, express=True) for r, k in self.keys.items()}
        try:
            for i in paced_frames(len(self.frames), self.rate_hz, self.stop):
                fr = self.frames[i]
                if self.on_frame is not None:
                    self.on_frame(i)
                now = time.time()
                self.sent_at[i] = now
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

    def ours(self, event: dict[str, Any], sent_after: float = 0.0) -> bool:
        """Whether a peer's event on a frame is about one of these frames, sent after
        ``sent_after`` (wall time): read after this publisher sent that frame index (a test's
        publisher reuses the indices of the one before, whose last decisions may still be on
        their way)."""
        sent = self.sent_at.get(event["frame"])
        return sent is not None and event["_rx"] >= sent and sent > sent_after

    def join(self, timeout: float) -> None:
        self.done.wait(timeout)
        self.stop.set()
        self.thread.join(2)
