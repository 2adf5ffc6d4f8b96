"""Where the names of ``swarm eval association`` go wrong: scoring only, from the truth.

Each detection that a robot names is one *event*: (frame, robot, true worker, fleet id,
the robot's own track). Per episode, a worker's *main id* is the fleet id that names most of
its detections, and an id *belongs* to the worker it names most often (what IDF1's best
one-to-one matching nearly always picks). A detection named by anything but its worker's
main id is an error of one of two kinds:

- ``second_id``: an id that belongs to the right worker, but not its main one (a second name
  that was never merged, or one minted where the old name was lost);
- ``other_worker_id``: an id that belongs to another worker (a swap where workers met).

Each kind is split by whether, in that frame, another robot names the worker by its main id
(``disputed``: the robots disagree) or none does (``fleet_wide``: the fleet agrees on the
wrong name). ``idf1_tracks`` is the IDF1 that the robots' trackers allow: every own track
named by the worker it followed most, so that only the trackers' own swaps cost. The
difference to ``idf1`` is what the fleet-id rules lose.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Sequence

from sim_bridge.mot_score import MotEvents, mot_metrics

# (frame, robot index, true worker, fleet id, the robot's own track id)
Event = tuple[int, int, int, int, int]

KINDS = ("second_id_disputed", "second_id_fleet_wide", "other_worker_id_disputed",
         "other_worker_id_fleet_wide")


def error_kinds(events: Sequence[Event]) -> Counter:
    """Counts of every kind of :data:`KINDS` and ``ok`` in one episode's events."""
    by_worker: dict[int, Counter] = defaultdict(Counter)
    by_id: dict[int, Counter] = defaultdict(Counter)
    by_frame: dict[int, list[Event]] = defaultdict(list)
    for ev in events:
        _, _, w, h, _ = ev
        by_worker[w][h] += 1
        by_id[h][w] += 1
        by_frame[ev[0]].append(ev)
    main = {w: c.most_common(1)[0][0] for w, c in by_worker.items()}
    owner = {h: c.most_common(1)[0][0] for h, c in by_id.items()}
    out: Counter = Counter()
    for frame_events in by_frame.values():
        for _, robot, w, h, _ in frame_events:
            if h == main[w]:
                out["ok"] += 1
                continue
            kind = "second_id" if owner[h] == w else "other_worker_id"
            disputed = any(e[1] != robot and e[2] == w and e[3] == main[w]
                           for e in frame_events)
            out[f"{kind}_{'disputed' if disputed else 'fleet_wide'}"] += 1
    return out


def tracks_named_by_truth(events: Sequence[Event], robots: int) -> MotEvents:
    """The episode's MOT events with every own track named by the worker it followed most."""
    follows: dict[tuple[int, int], Counter] = defaultdict(Counter)
    for _, robot, w, _, track in events:
        follows[(robot, track)][w] += 1
    name = {key: c.most_common(1)[0][0] for key, c in follows.items()}
    rows: dict[int, tuple[list[int], list[int]]] = {}
    for frame, robot, w, _, track in events:
        gt, hyp = rows.setdefault(frame * robots + robot, ([], []))
        gt.append(w)
        hyp.append(name[(robot, track)])
    return [(fid, gt, hyp) for fid, (gt, hyp) in sorted(rows.items())]


def naming_report(episodes: Sequence[Sequence[Event]], robots: int) -> dict[str, float]:
    """``idf1_tracks`` and the share of all named detections of each error kind."""
    total: Counter = Counter()
    for events in episodes:
        total += error_kinds(events)
    n = sum(total.values())
    out = {"idf1_tracks": mot_metrics([tracks_named_by_truth(ev, robots)
                                       for ev in episodes])["idf1"]}
    out.update({k: total[k] / n if n else float("nan") for k in KINDS})
    return out
