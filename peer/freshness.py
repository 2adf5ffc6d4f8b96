"""Never stale output: which own frames and rounds are too old to decide.

A decision about a frame the robot should long have left behind is worse than none: the
others have moved on and a reader takes it for news. The bound is ``late_frames`` (default 2)
frames behind the newest own frame received:

* **by index**: a frame (or a round still gathering) more than the bound behind the newest
  frame taken in is dropped undecided;
* **by time**, for when the newer frames have not been taken in yet (the process was frozen,
  or its queue backed up, and they are still on their way): a frame that arrives more than
  the bound's worth of frame periods later than frames usually do (its source timestamp
  against the usual delay, so a constant clock offset between hosts does not matter), and a
  round older than that bound (at least the two gathering deadlines).

A delay that stays "late" for REBASE_S of local time is a clock that moved, not a backlog (a
backlog drains in a burst): the usual delay is learnt again rather than dropping every frame.
"""

from __future__ import annotations

from collections import deque

import numpy as np

DEFAULT_PERIOD_S = 0.1  # the contract's 10 Hz until measured
TOLERANCE_S = 0.05  # jitter allowed on top of the bound
REBASE_S = 1.0


class Freshness:
    def __init__(self, late_frames: int, min_round_s: float) -> None:
        self.late_frames = late_frames
        self.min_round_s = min_round_s  # the gathering deadlines: a round may take that long
        self._delays: deque[float] = deque(maxlen=32)  # wall arrival - source ts, accepted
        self._periods: deque[float] = deque(maxlen=32)
        self._prev: tuple[int, float] | None = None  # (index, source ts) of the last accepted
        self._late_since: float | None = None
        self.rebased = 0

    def period_s(self) -> float:
        if len(self._periods) < 4:
            return DEFAULT_PERIOD_S
        return float(min(1.0, max(0.01, np.median(np.fromiter(self._periods, float)))))

    def stale_index(self, frame: int, newest: int) -> bool:
        return frame < newest - self.late_frames

    def frame_late(self, frame: int, ts: float, wall: float, now: float) -> bool:
        """Own frame ``frame`` with source timestamp ``ts`` arrives at ``wall`` (unix s),
        ``now`` (monotonic): late by time? Accepted frames feed the usual delay."""
        delay = wall - ts
        late = False
        if len(self._delays) >= 4:
            base = float(np.median(np.fromiter(self._delays, float)))
            late = delay - base > self.late_frames * self.period_s() + TOLERANCE_S
        if late:
            if self._late_since is None:
                self._late_since = now
            if now - self._late_since <= REBASE_S:
                return True
            self._delays.clear()
            self.rebased += 1
        self._late_since = None
        self._delays.append(delay)
        if self._prev is not None and frame > self._prev[0]:
            self._periods.append((ts - self._prev[1]) / (frame - self._prev[0]))
        self._prev = (frame, ts)
        return False

    def round_limit_s(self) -> float:
        """A round older than this (local seconds since its frame came) is not decided."""
        return max((self.late_frames + 1) * self.period_s(), self.min_round_s) + TOLERANCE_S

    def reset(self) -> None:
        """A new episode: frame indices start over (the clocks did not change)."""
        self._prev = None
