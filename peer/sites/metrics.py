"""What a sites run did, phase by phase, from the robots' decision events and the sim's truth.

Pure functions over plain data (tested without a network). A decision is *cross-site* when
the robots whose votes it counted (its ``voters``, the robot itself included when it saw the
worker) belong to more than one site. A robot *stalls* when it saw a worker (the sim's truth
log: one of its detections is a worker) for more than ``stall_s`` of consecutive frames
without deciding any of them.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

PHASES = ("joined", "partitioned", "healed")


@dataclass(frozen=True)
class Window:
    name: str
    start: float  # unix s, inclusive
    end: float  # unix s, exclusive

    def __contains__(self, t: float) -> bool:
        return self.start <= t < self.end


def cross_site(voters: Iterable[str], site_of: Callable[[str], int]) -> bool:
    return len({site_of(v) for v in voters}) > 1


def stalled(robot: str, seen_frames: list[int], decided: set[int], max_gap: int) -> bool:
    """More than ``max_gap`` consecutive frames (by index) seen and none decided."""
    run = 0
    prev = None
    for f in sorted(seen_frames):
        if prev is not None and f != prev + 1:
            run = 0
        run = 0 if f in decided else run + 1
        if run > max_gap:
            return True
        prev = f
    return False


def phase_report(w: Window, decisions: list[dict[str, Any]], truth: list[dict[str, Any]],
                 site_of: Callable[[str], int], robots: list[str], rate_hz: float,
                 stall_s: float = 1.0, cross_from: float | None = None) -> dict[str, Any]:
    """``cross_from``: count cross-site decisions from then on only (the cut must first be
    noticed: within the lease); everything else counts over the whole window."""
    decs = [d for d in decisions if d["t"] in w]
    start = w.start if cross_from is None else cross_from
    cross = [d for d in decs if d["t"] >= start and cross_site(d.get("voters") or [], site_of)]
    modes = Counter(d["mode"] for d in decs if d.get("seen") and d.get("mode"))
    frames = [tr for tr in truth if tr["ts"] in w]
    decided: dict[str, set[int]] = {r: set() for r in robots}
    for d in decisions:  # a frame of the phase may be decided just after it ends
        decided.setdefault(d["robot"], set()).add(int(d["frame"]))
    max_gap = round(stall_s * rate_hz)
    stall = []
    lost: dict[str, int] = {}
    for r in robots:
        seen = [int(tr["frame"]) for tr in frames if tr["seen"].get(r)]
        lost[r] = sum(1 for f in seen if f not in decided[r])
        if stalled(r, seen, decided[r], max_gap):
            stall.append(r)
    return {"name": w.name, "cross_site_decisions": len(cross),
            "modes": dict(sorted(modes.items())), "stalled_robots": stall,
            "decisions": len(decs), "seen_frames_undecided": lost,
            "window_s": round(w.end - w.start, 3)}


def cut_and_heal(decisions: list[dict[str, Any]], site_of: Callable[[str], int], t_cut: float,
                 t_heal: float) -> tuple[float | None, float | None]:
    """(cut to the last cross-site decision before the heal, heal to the first one after)."""
    cross = sorted(d["t"] for d in decisions if cross_site(d.get("voters") or [], site_of))
    before = [t for t in cross if t_cut <= t < t_heal]
    after = [t for t in cross if t >= t_heal]
    cut_s = round(before[-1] - t_cut, 3) if before else 0.0
    heal_s = round(after[0] - t_heal, 3) if after else None
    return cut_s, heal_s


def sim_behind(truth: list[dict[str, Any]], rate_hz: float) -> dict[str, float]:
    """How far the sim's frames fell behind its own schedule (s): on an overloaded host it
    publishes late, then catches up in a burst, and the robots drop the burst's old frames
    (never stale output): what looks like a stall then is the sim's."""
    if not truth:
        return {"p50": 0.0, "max": 0.0}
    t0 = truth[0]["ts"] - truth[0]["frame"] / rate_hz
    lags = sorted(tr["ts"] - t0 - tr["frame"] / rate_hz for tr in truth)
    return {"p50": round(lags[len(lags) // 2], 3), "max": round(lags[-1], 3)}


def membership_settled(peers_events: dict[str, list[dict[str, Any]]],
                       want: dict[str, set[str]], since: float) -> float | None:
    """Seconds from ``since`` until every robot's live set (its ``peers`` events) was
    ``want[robot]``; None if some robot never got there."""
    worst = 0.0
    for robot, target in want.items():
        hit = next((e["t"] for e in peers_events.get(robot, [])
                    if e["t"] >= since and set(e["alive"]) == target), None)
        if hit is None:
            return None
        worst = max(worst, hit - since)
    return round(worst, 3)
