"""Admission control for everything another robot (or anyone on the network) sends us.

Decoding itself is strict and lives in ``codec`` (version, sizes, dtypes, NaN). The guard adds
what only a running peer knows: does the robot in the payload match the robot in the key, is
that robot alive (does it hold a liveliness token), is the frame plausible (not far behind the
newest frame: stale; not far ahead: bogus) and has the same (robot, human, frame, kind) been
seen already (replay). Every rejection is counted by reason and logged, rate-limited, so that a
flood of garbage costs one log line per reason per second and never an exception.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable

log = logging.getLogger("peer.guard")

# Reasons, as they appear in the info reply and the summary events. The first ones are the
# codec's own (CodecError.reason), the rest are the peer's.
UNDECODABLE = "undecodable"  # not msgpack, trailing bytes, ...
VERSION = "version"  # schema version we do not speak
SCHEMA = "schema"  # not a map, missing / unknown fields, wrong types
SIZE = "size"  # arrays of the wrong length, payload too large
RANGE = "range"  # values outside their range (ids, labels, modes, probabilities)
NONFINITE = "nonfinite"  # NaN or infinite numbers
KEY = "key"  # a key expression outside the contract
MISMATCH = "mismatch"  # payload robot / human differs from the key's
SPOOF = "spoof"  # someone else publishing on this robot's own keys
UNKNOWN_ROBOT = "unknown_robot"  # no liveliness token for that robot
STALE = "stale"  # frame far behind the newest one
FUTURE = "future"  # frame far ahead of the newest one
REPLAY = "replay"  # (robot, human, frame, kind) seen before
FLOOD = "flood"  # beyond the sender's budget (peer/budget.py)
UNANNOUNCED = "unannounced"  # about a human the sender did not announce in its `seen`
OVERLOAD = "overload"  # our receive queue was full: shed in the Zenoh callback (peer/node.py)
LATE = "late"  # own frame (or its round) more than the bound behind the newest one
FRAME_JUMP = "frame_jump"  # own frame index jumped, from a source we do not follow
SOURCE = "source"  # own frame from a source other than the one we follow (no jump)
REASONS = (UNDECODABLE, VERSION, SCHEMA, SIZE, RANGE, NONFINITE, KEY, MISMATCH, SPOOF,
           UNKNOWN_ROBOT, STALE, FUTURE, REPLAY, FLOOD, UNANNOUNCED, OVERLOAD, LATE, FRAME_JUMP,
           SOURCE)
_LOUD = frozenset({UNDECODABLE, VERSION, SCHEMA, SIZE, RANGE, NONFINITE, MISMATCH, SPOOF,
                   FLOOD, UNANNOUNCED, OVERLOAD, FRAME_JUMP, SOURCE})


class RateLimitedLog:
    """At most ``rate`` lines per key per second; the count of suppressed lines rides along."""

    def __init__(self, logger: logging.Logger, rate_per_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.logger = logger
        self.period = 1.0 / rate_per_s
        self.clock = clock
        self._last: dict[str, float] = {}
        self._suppressed: Counter[str] = Counter()

    def log(self, level: int, key: str, msg: str, *args: object) -> bool:
        now = self.clock()
        last = self._last.get(key)
        if last is not None and now - last < self.period:
            self._suppressed[key] += 1
            return False
        self._last[key] = now
        n = self._suppressed.pop(key, 0)
        if n:
            msg += f" (+{n} similar suppressed)"
        self.logger.log(level, msg, *args)
        return True


class Guard:
    def __init__(self, me: str, *, is_alive: Callable[[str], bool], stale_frames: int = 20,
                 future_frames: int = 50, log_rate_per_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.me = me
        self.is_alive = is_alive
        self.stale_frames = stale_frames
        self.future_frames = future_frames
        self.by_reason: Counter[str] = Counter()
        self.accepted: Counter[str] = Counter()
        self.current: int | None = None  # newest own frame index
        # Replay memory, per frame: (robot, human, kind) admitted; whole frames are forgotten
        # once they fall below the stale horizon.
        self._seen: dict[int, set[tuple[str, int, str]]] = {}
        self._rl = RateLimitedLog(log, log_rate_per_s, clock)

    # -- bookkeeping -------------------------------------------------------------------------
    def reject(self, reason: str, kind: str, detail: str = "", count: int = 1) -> None:
        self.by_reason[reason] += count
        # Malformed or forged input is worth a warning; stale / unknown / replayed traffic is
        # what a lossy, churning network produces anyway: debug.
        level = logging.WARNING if reason in _LOUD else logging.DEBUG
        self._rl.log(level, reason, "%s: rejected %s message: %s%s", self.me, kind, reason,
                     f" ({detail})" if detail else "")

    @property
    def total(self) -> int:
        return sum(self.by_reason.values())

    def as_dict(self) -> dict[str, int]:
        return dict(sorted(self.by_reason.items()))

    def advance(self, frame: int) -> None:
        """Our own newest frame; prunes the replay memory below the stale horizon."""
        if self.current is None or frame > self.current:
            self.current = frame
            horizon = frame - self.stale_frames
            for f in [f for f in self._seen if f < horizon]:
                del self._seen[f]

    def reset(self) -> None:
        """A new episode started (frame indices went back): forget frames and replays."""
        self.current = None
        self._seen.clear()

    # -- the checks --------------------------------------------------------------------------
    def admit(self, kind: str, *, key_robot: str, msg_robot: str, frame: int,
              human: int, key_human: int | None = None) -> str | None:
        """Semantic checks on a decoded message. Returns None when admitted, else the reason
        (already counted). Messages from ourselves never get here (the node skips them)."""
        if msg_robot != key_robot:
            self.reject(MISMATCH, kind, f"key robot {key_robot!r}, payload robot {msg_robot!r}")
            return MISMATCH
        if key_human is not None and key_human != human:
            self.reject(MISMATCH, kind, f"key human {key_human}, payload human {human}")
            return MISMATCH
        if not self.is_alive(msg_robot):
            self.reject(UNKNOWN_ROBOT, kind, f"robot {msg_robot!r} holds no liveliness token")
            return UNKNOWN_ROBOT
        if self.current is not None:
            if frame < self.current - self.stale_frames:
                self.reject(STALE, kind, f"frame {frame}, current {self.current}")
                return STALE
            if frame > self.current + self.future_frames:
                self.reject(FUTURE, kind, f"frame {frame}, current {self.current}")
                return FUTURE
        ident = (msg_robot, int(human), kind)
        of_frame = self._seen.setdefault(int(frame), set())
        if ident in of_frame:
            self.reject(REPLAY, kind, f"{msg_robot} human {human} frame {frame} again")
            return REPLAY
        of_frame.add(ident)
        self.accepted[kind] += 1
        return None
