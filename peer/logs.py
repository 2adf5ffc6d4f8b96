"""The peer's event stream on stdout: mode changes, per-frame decisions, summaries.

Text (default): one human-readable line per mode change and per summary, e.g.

    12:03:04.512 r1 human=0 frame=57 mode collective-4 -> collective-3 peers=[r2,r4]

JSON (``--log-json``): one JSON object per line for every event, each with ``t`` (unix s),
``robot`` and ``event``:

    {"t": ..., "robot": "r1", "event": "mode", "human": 0, "frame": 57,
     "from": "collective-4", "to": "collective-3", "peers": ["r2", "r4"]}
    {"t": ..., "robot": "r1", "event": "decision", "human": 0, "frame": 57, "pred": 2,
     "n": 3, "voters": [...], "seen": true, "vote": 2, "conf": 0.91, "mode": "collective-3",
     "latency_ms": 4.2, ...}
    {"t": ..., "robot": "r1", "event": "summary", "final": false, "frames": ..., ...}

Diagnostics (rejections, errors) go through :mod:`logging` to stderr, never to this stream,
so a tool can parse stdout line by line.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TextIO


def format_mode_line(robot: str, human: int, frame: int, old: str, new: str,
                     peers: list[str], t: float | None = None) -> str:
    t = time.time() if t is None else t
    stamp = time.strftime("%H:%M:%S", time.localtime(t)) + f".{int((t % 1) * 1000):03d}"
    return (f"{stamp} {robot} human={human} frame={frame} mode {old} -> {new} "
            f"peers=[{','.join(peers)}]")


class EventLog:
    def __init__(self, robot: str, *, json_lines: bool = False,
                 stream: TextIO | None = None, defer: bool = False) -> None:
        self.robot = robot
        self.json_lines = json_lines
        self.stream = stream if stream is not None else sys.stdout
        # defer: keep lines until flush(), so that the node publishes first and logs after.
        self.defer = defer
        self._pending: list[str | dict[str, Any]] = []  # lines, or JSON objects to encode
        self._pending_since: float | None = None  # monotonic time of the oldest pending line
        self._lock = threading.Lock()
        self.lines = 0
        # Set when the stream cannot be written (e.g. stdout is /dev/full): the node stops.
        self.failed: OSError | None = None

    def _write(self, item: str | dict[str, Any]) -> None:
        """A text line, or a JSON object (encoded when written: deferred, off the frame's
        critical path, so the vote or decision that caused the event leaves first)."""
        with self._lock:
            if self.defer:
                if not self._pending:
                    self._pending_since = time.monotonic()
                self._pending.append(item)
                return
            self._emit([item])

    def _emit(self, items: list[str | dict[str, Any]]) -> None:
        if self.failed is not None:
            return
        lines = [x if isinstance(x, str) else _dumps(x) for x in items]
        try:
            self.stream.write("".join(x + "\n" for x in lines))
            self.stream.flush()
            self.lines += len(lines)
        except (BrokenPipeError, ValueError):
            pass  # reader gone (demo ended) or stream closed: keep running quietly
        except OSError as exc:  # no space, I/O error: the events are lost, say so and stop
            self.failed = exc
            silence_stdout(self.stream)

    def pending_s(self) -> float:
        """How long the oldest deferred line has waited, seconds (0 if none)."""
        since = self._pending_since
        return 0.0 if since is None else time.monotonic() - since

    def flush(self) -> None:
        with self._lock:
            if self._pending:
                items, self._pending = self._pending, []
                self._pending_since = None
                self._emit(items)

    def _json(self, event: str, fields: dict[str, Any]) -> None:
        self._write({"t": round(time.time(), 6), "robot": self.robot, "event": event, **fields})

    def mode(self, human: int, frame: int, old: str, new: str, peers: list[str]) -> None:
        if self.json_lines:
            self._json("mode", {"human": human, "frame": frame, "from": old, "to": new,
                                "peers": list(peers)})
        else:
            self._write(format_mode_line(self.robot, human, frame, old, new, peers))

    def merge(self, frame: int, old: int, new: int) -> None:
        """Our track of worker ``old`` goes by the fleet's id ``new`` from ``frame`` on."""
        if self.json_lines:
            self._json("merge", {"frame": frame, "from": old, "to": new})
        else:
            self._write(f"{_stamp()} {self.robot} worker {old} -> {new} at frame {frame}")

    def decision(self, **fields: Any) -> None:
        if self.json_lines:
            self._json("decision", fields)

    def peers(self, alive: list[str], joined: str | None = None, left: str | None = None) -> None:
        if self.json_lines:
            self._json("peers", {"alive": alive, "joined": joined, "left": left})
        else:
            what = f"+{joined}" if joined else f"-{left}"
            self._write(f"{_stamp()} {self.robot} peers {what} alive=[{','.join(alive)}]")

    def summary(self, data: dict[str, Any], *, final: bool) -> None:
        if self.json_lines:
            self._json("summary", {"final": final, **data})
        else:
            modes = " ".join(f"{m}:{c}" for m, c in sorted(data.get("mode_frames", {}).items()))
            self._write(
                f"{_stamp()} {self.robot} {'final ' if final else ''}summary "
                f"frames={data.get('frames')} dropped={data.get('dropped')} "
                f"rejected={data.get('rejected')} late={data.get('late')} modes[{modes}] "
                f"e2e_p50_ms={data.get('latency_ms', {}).get('p50')}")

    def clash(self, data: dict[str, Any]) -> None:
        """Another live process holds this robot id (peer/identity.py)."""
        if self.json_lines:
            self._json("clash", data)
        else:
            self._write(f"{_stamp()} {self.robot} clash: another process holds this robot id "
                        f"(zid {data.get('other_zid')}); publishing={data.get('publishing')}")

    def started(self, data: dict[str, Any]) -> None:
        if self.json_lines:
            self._json("start", data)
        else:
            self._write(f"{_stamp()} {self.robot} started fleet={data.get('fleet')} "
                        f"drop={data.get('drop')} zid={data.get('zid')}")


def silence_stdout(stream: Any = None) -> None:
    """After a failed write to stdout: point fd 1 at /dev/null, so that the buffered rest
    does not fail again (with a traceback-like warning) when the interpreter exits."""
    import os

    if stream is None or stream is sys.stdout or stream is sys.__stdout__:
        try:
            fd = os.open(os.devnull, os.O_WRONLY)
            os.dup2(fd, 1)
            os.close(fd)
        except OSError:
            pass


def write_event_log(path: Path, events: Iterable[dict[str, Any]]) -> None:
    """``events`` as JSON lines (what ``--log-json`` prints, one compact object a line): the
    files ``swarm plot timeline`` and the scorers read back."""
    path.write_text("".join(_dumps(e) + "\n" for e in events))


def _dumps(obj: dict[str, Any]) -> str:
    return json.dumps(obj, separators=(",", ":"), default=_jsonable)


def _stamp() -> str:
    t = time.time()
    return time.strftime("%H:%M:%S", time.localtime(t)) + f".{int((t % 1) * 1000):03d}"


def _jsonable(o: Any) -> Any:
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(o, set | frozenset | tuple):
        return sorted(o) if isinstance(o, set | frozenset) else list(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
