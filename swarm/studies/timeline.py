"""Mode timelines from the peers' JSON log lines (``swarm peer --log-json``, ``peer.logs``).

Each ``decision`` line carries the robot, human, frame, the robot's active ``mode`` (None when
it did not see the human) and ``n``, the number of votes behind the decision. Lines that are
not JSON objects, other events and decisions with missing or mistyped fields are skipped and
counted, never fatal: a log cut off mid-line still plots.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TimelinePoint:
    robot: str
    human: int
    frame: int
    mode: str | None
    n: int


@dataclass
class Timeline:
    points: list[TimelinePoint] = field(default_factory=list)
    skipped: int = 0        # malformed lines or decisions
    other_events: int = 0   # well-formed lines that are not decisions

    def robots(self) -> list[str]:
        return sorted({p.robot for p in self.points})

    def humans(self) -> list[int]:
        return sorted({p.human for p in self.points})

    def series(self, robot: str, human: int) -> list[TimelinePoint]:
        return sorted((p for p in self.points if p.robot == robot and p.human == human),
                      key=lambda p: p.frame)


def parse_lines(lines: Iterable[str], into: Timeline | None = None) -> Timeline:
    tl = into if into is not None else Timeline()
    for line in lines:
        line = line.strip()
        if not line:
            continue
        try:
            ev = json.loads(line)
        except ValueError:
            tl.skipped += 1
            continue
        if not isinstance(ev, dict):
            tl.skipped += 1
            continue
        if ev.get("event") != "decision":
            tl.other_events += 1
            continue
        robot, human, frame, n, mode = (ev.get(k) for k in ("robot", "human", "frame", "n",
                                                              "mode"))
        if (not isinstance(robot, str) or not _is_int(human) or not _is_int(frame)
                or not _is_int(n) or not (mode is None or isinstance(mode, str))):
            tl.skipped += 1
            continue
        tl.points.append(TimelinePoint(robot, int(human), int(frame), mode, int(n)))
    return tl


def read_logs(paths: Sequence[Path | str]) -> Timeline:
    tl = Timeline()
    for p in paths:
        with open(p, encoding="utf-8", errors="replace") as fh:
            parse_lines(fh, tl)
    if tl.skipped:
        log.warning("timeline: skipped %d malformed line(s) in %d file(s)", tl.skipped,
                    len(paths))
    return tl


def mode_level(mode: str | None) -> int:
    """0 no vote (human unseen), 1 ego, n collective-n."""
    if mode is None:
        return 0
    if mode == "ego":
        return 1
    if mode.startswith("collective-") and mode[len("collective-"):].isdigit():
        return int(mode[len("collective-"):])
    raise ValueError(f"unknown mode {mode!r}")


def _is_int(x: object) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)
