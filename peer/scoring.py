"""Scoring a networked run against the sim's ground truth (``swarm demo``'s summary).

Inputs: every robot's JSON events (``decision``, ``mode``, ``summary``) and the truth labels
per frame and human from ``swarm/<fleet>/sim/truth``. A decision event carries the consensus
``pred``, whether the robot itself saw the human (``seen``), its own ``vote`` and ``mode``
then, and the row of its own detection of that worker (``det``); no event carries a label, so
the peers never see the truth.

Decisions are keyed by the fleet ids the robots agreed on, not by the simulator's worker ids.
The truth's ``views`` say which worker each robot's detection rows are; a fleet id names, in a
frame, the worker that most of the detections carrying it are (``fleet_truth``), and is scored
against that worker's label. ``id_agreement`` is the share of (frame, worker) pairs seen by two
robots or more in which they all used one fleet id.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np


def _pct(xs: list[float], q: float) -> float | None:
    return round(float(np.percentile(xs, q)), 3) if xs else None


def _share(num: int, den: int) -> float | None:
    return round(num / den, 4) if den else None


Views = dict[int, dict[str, dict[int, int]]]  # frame -> robot -> detection row -> worker


def fleet_truth(robots: list[str], events: dict[str, list[dict[str, Any]]], views: Views
                ) -> tuple[dict[tuple[int, int], int], float | None]:
    """(frame, fleet id) -> the true worker most of its detections are, and id agreement."""
    votes: dict[tuple[int, int], Counter[int]] = {}
    names: dict[tuple[int, int], set[int]] = {}  # (frame, worker) -> fleet ids used
    seers: dict[tuple[int, int], int] = {}
    for r in robots:
        for e in events.get(r, []):
            if e.get("event") != "decision" or e.get("det") is None:
                continue
            f = int(e["frame"])
            w = views.get(f, {}).get(r, {}).get(int(e["det"]))
            if w is None:
                continue
            votes.setdefault((f, int(e["human"])), Counter())[w] += 1
            names.setdefault((f, w), set()).add(int(e["human"]))
            seers[(f, w)] = seers.get((f, w), 0) + 1
    mapping = {k: c.most_common(1)[0][0] for k, c in votes.items()}
    shared = [k for k, n in seers.items() if n >= 2]
    agree = _share(sum(1 for k in shared if len(names[k]) == 1), len(shared))
    return mapping, agree


def decision_table(robots: list[str], events: dict[str, list[dict[str, Any]]]
                   ) -> dict[tuple[int, int], dict[str, dict[str, Any]]]:
    """(frame, human) -> robot -> that robot's decision event."""
    table: dict[tuple[int, int], dict[str, dict[str, Any]]] = {}
    for r in robots:
        for e in events.get(r, []):
            if e.get("event") == "decision":
                table.setdefault((int(e["frame"]), int(e["human"])), {})[r] = e
    return table


def full_view_mode(robots: list[str], events: dict[str, list[dict[str, Any]]]) -> str:
    """The mode of a frame every robot sees: collective-n, n capped at the banks' n_max (a
    fleet larger than the largest model runs collective-n_max with everyone in view)."""
    n = len(robots)
    n_max = min((int(e["models"]["n_max"]) for r in robots for e in events.get(r, [])
                 if e.get("event") == "start" and isinstance(e.get("models"), dict)
                 and isinstance(e["models"].get("n_max"), int)), default=n)
    return f"collective-{min(n, n_max)}" if n > 1 else "ego"


def robot_row(robot: str, evs: list[dict[str, Any]], label: Callable[[int, int], int | None],
              table: dict[tuple[int, int], dict[str, dict[str, Any]]],
              full_view: set[tuple[int, int]], visible: set[int], frames_total: int,
              full_mode: str) -> tuple[dict[str, Any], tuple[int, int], list[float]]:
    """One robot's row of the summary, its (correct, scored) consensus counts and its
    decision latencies."""
    decs = [e for e in evs if e.get("event") == "decision"]
    frames = {int(e["frame"]) for e in decs}
    modes: Counter[str] = Counter(e["mode"] for e in decs if e.get("seen") and e.get("mode"))
    own_ok = own_n = cons_ok = cons_n = 0
    for e in decs:
        lab = label(int(e["frame"]), int(e["human"]))
        if lab is None:
            continue
        cons_n += 1
        cons_ok += int(e["pred"]) == lab
        if e.get("seen") and e.get("vote") is not None:
            own_n += 1
            own_ok += int(e["vote"]) == lab
    lat = [float(e["latency_ms"]) for e in decs if e.get("latency_ms") is not None]
    n_switch = sum(1 for e in evs if e.get("event") == "mode" and e.get("from") != "none")
    final = next((e for e in reversed(evs) if e.get("event") == "summary"), {})
    fv_mine = [fh for fh in full_view if robot in table[fh]]
    row = {
        "robot": robot,
        "frames": len(frames),
        "decided_share": _share(len(frames), frames_total),
        "decided_share_visible": _share(len(frames & visible), len(visible)),
        "mode_frames": dict(sorted(modes.items())),
        "acc": _share(own_ok, own_n),
        "consensus_acc": _share(cons_ok, cons_n),
        "dropped": int(final.get("dropped", 0)),
        "dropped_by_kind": final.get("dropped_by_kind", {}),
        "rejected": int(final.get("rejected", 0)),
        "rejected_by_reason": final.get("rejected_by_reason", {}),
        "late": int(final.get("late", 0)),
        "switches": n_switch,
        "full_view_frames": len(full_view),
        "full_view_collective": sum(1 for fh in fv_mine
                                    if table[fh][robot].get("mode") == full_mode),
        "collective_sizes": sorted({m for m in modes if m.startswith("collective-")},
                                   key=lambda m: int(m.split("-")[1])),
        "latency_ms": {"p50": _pct(lat, 50), "p99": _pct(lat, 99)},
    }
    return row, (cons_ok, cons_n), lat


def summarize(robots: list[str], events: dict[str, list[dict[str, Any]]],
              truth: dict[int, dict[int, int]], *, drop: float, seconds: float,
              extra: dict[str, Any] | None = None, views: Views | None = None
              ) -> dict[str, Any]:
    """``truth``: frame -> worker -> label; ``views`` (see the module docstring): without it
    the fleet ids are taken for the workers' own ids."""
    n = len(robots)
    frames_total = len(truth)
    mapping, id_agreement = fleet_truth(robots, events, views) if views is not None else ({},
                                                                                          None)

    def label(frame: int, human: int) -> int | None:
        w = mapping.get((frame, human), human if views is None else None)
        return None if w is None else truth.get(frame, {}).get(w)

    table = decision_table(robots, events)
    full_view = {fh for fh, by in table.items()
                 if len(by) == n and all(by[r].get("seen") for r in robots)}
    # Frames in which at least one robot saw a human (a robot that sees always decides).
    visible = {f for (f, _h), by in table.items() if any(e.get("seen") for e in by.values())}
    full_mode = full_view_mode(robots, events)
    rows = []
    cons_ok = cons_n = 0
    lat_all: list[float] = []
    for r in robots:
        row, (ok, scored), lat = robot_row(r, events.get(r, []), label, table, full_view,
                                           visible, frames_total, full_mode)
        rows.append(row)
        cons_ok, cons_n = cons_ok + ok, cons_n + scored
        lat_all += lat
    everyone = [by for by in table.values() if len(by) == n]
    agree = sum(1 for by in everyone if len({int(e["pred"]) for e in by.values()}) == 1)
    fv_total = len(full_view) * n
    fv_coll = sum(row["full_view_collective"] for row in rows)
    out = {
        "robots": rows,
        "frames": frames_total,
        "frames_visible": len(visible),
        "agreement": _share(agree, len(everyone)),
        "id_agreement": id_agreement,
        "consensus_acc": _share(cons_ok, cons_n),
        "switches": sum(row["switches"] for row in rows),
        "drop": drop,
        "seconds": seconds,
        "full_view": {"frames": len(full_view), "mode": full_mode,
                      "share_in_mode": _share(fv_coll, fv_total)},
        "latency_ms": {"p50": _pct(lat_all, 50), "p99": _pct(lat_all, 99)},
    }
    out.update(timeliness(robots, events, views))
    if extra:
        out.update(extra)
    return out


def timeliness(robots: list[str], events: dict[str, list[dict[str, Any]]],
               views: Views | None) -> dict[str, Any]:
    """``seen_decided``: of the (robot, frame) pairs in which the robot's detections hold a
    worker (the truth's ``views``), the share it decided with its own vote (``seen``);
    ``late``: robot-frames decided after the robot's next frame had arrived (``after_next``)
    plus frames dropped undecided as late, over all the robot-frames taken in."""
    seen_pairs = {(r, f) for f, by in (views or {}).items() for r, rows in by.items()
                  if rows and r in robots}
    decided: set[tuple[str, int]] = set()
    own: set[tuple[str, int]] = set()
    after: set[tuple[str, int]] = set()
    dropped = 0
    for r in robots:
        evs = events.get(r, [])
        for e in evs:
            if e.get("event") != "decision":
                continue
            key = (r, int(e["frame"]))
            decided.add(key)
            if e.get("seen"):
                own.add(key)
            if e.get("after_next"):
                after.add(key)
        final = next((e for e in reversed(evs) if e.get("event") == "summary"), {})
        # Own frames (or their rounds) dropped undecided as too old (peer/guard.py LATE).
        dropped += int((final.get("rejected_by_reason") or {}).get("late", 0))
    taken = len(decided) + dropped
    return {
        "seen_decided": {"pairs": len(seen_pairs), "decided": len(seen_pairs & own),
                         "share": _share(len(seen_pairs & own), len(seen_pairs))},
        "late": {"after_next": len(after), "dropped_late": dropped, "robot_frames": taken,
                 "share": _share(len(after) + dropped, taken)},
    }


def sim_rate(frame_ts: dict[int, float], target_hz: float) -> dict[str, Any]:
    """``sim_rate_hz``: the frame rate the sim achieved over the run (frames per second between
    its first and last truth message) beside its clock's. A saturated host slows the sim down
    rather than skipping frames, and every figure of the run is then at the achieved rate."""
    ts = sorted(frame_ts.values())
    span = ts[-1] - ts[0] if len(ts) > 1 else 0.0
    achieved = round((len(ts) - 1) / span, 2) if span > 0 else None
    return {"sim_rate_hz": {"target": target_hz, "achieved": achieved}}


# A run with more late robot-frames than this gets a note under its table.
LATE_NOTE_SHARE = 0.10


def rate_warning(summary: dict[str, Any], share: float = 0.95) -> str | None:
    """A line for a run whose sim fell behind its clock (below ``share`` of it), or whose
    robots did (``late`` above LATE_NOTE_SHARE); None for a run that kept up."""
    rate = summary.get("sim_rate_hz") or {}
    target, achieved = rate.get("target"), rate.get("achieved")
    if target and achieved is not None and achieved < share * target:
        return (f"the sim fell behind its {target:g} Hz clock ({achieved:g} Hz over the run): "
                "this host could not carry the fleet at that rate, so the latency and `late` "
                f"figures are at {achieved:g} Hz (a smaller fleet, a slower --rate or more "
                "cores)")
    late = (summary.get("late") or {}).get("share")
    if late is not None and late > LATE_NOTE_SHARE:
        clock = f" at {target:g} Hz" if target else ""
        return (f"{late:.0%} of the robots' frames were late (decided after their next frame "
                f"came, or dropped as too old): this host cannot carry the fleet{clock} (a "
                "smaller fleet, a slower --rate or more cores)")
    return None


def format_table(summary: dict[str, Any]) -> str:
    rows = summary["robots"]
    modes = sorted({m for r in rows for m in r["mode_frames"]},
                   key=lambda m: 0 if m == "ego" else int(m.split("-")[1]))
    head = ["robot", "frames", "decided", *modes, "acc", "cons_acc", "dropped", "rejected",
            "full_view", "p50_ms"]
    lines = [" | ".join(head), " | ".join("---" for _ in head)]

    def f(x: Any) -> str:
        if x is None:
            return "-"
        return f"{x:.3f}" if isinstance(x, float) else str(x)

    for r in rows:
        cells = [r["robot"], r["frames"], r["decided_share"],
                 *[r["mode_frames"].get(m, 0) for m in modes], r["acc"], r["consensus_acc"],
                 r["dropped"], r["rejected"],
                 f"{r['full_view_collective']}/{r['full_view_frames']}",
                 r["latency_ms"]["p50"]]
        lines.append(" | ".join(f(c) for c in cells))
    fv = summary["full_view"]
    lines.append("")
    lines.append(
        f"frames {summary['frames']}  agreement {f(summary['agreement'])}  "
        f"id agreement {f(summary.get('id_agreement'))}  "
        f"consensus_acc {f(summary['consensus_acc'])}  switches {summary['switches']}  "
        f"drop {summary['drop']}  full-view frames {fv['frames']} "
        f"({fv['mode']} on {f(fv['share_in_mode'])})  "
        f"latency p50 {f(summary['latency_ms']['p50'])} ms p99 "
        f"{f(summary['latency_ms']['p99'])} ms")
    rate = summary.get("sim_rate_hz")
    if rate and rate.get("achieved") is not None:
        lines[-1] += f"  sim {rate['achieved']:g} of {rate['target']:g} Hz"
    warning = rate_warning(summary)
    if warning:
        lines.append(f"note: {warning}")
    return "\n".join(lines)
