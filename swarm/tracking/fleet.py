r"""Fleet-wide worker ids without a leader (docs/association.md).

Every robot runs a :class:`FleetIds` over its own tracks and the :class:`TrackReport` s the
others share (one per tracked worker per frame: fleet id, the frame the id was minted, world
position and velocity, position uncertainty, appearance). The same deterministic rules run on
every robot, on the reports of frames before the current one, so robots that received the same
reports name the same worker alike:

1. **Keep.** A track that has a fleet id keeps it from frame to frame.
2. **Adopt.** A new track takes the id whose latest report predicts it best (Mahalanobis
   distance of the position, grown by how old the report is, plus the appearance distance;
   both gated; Hungarian over all new tracks at once). Candidates are the ids that no other
   own track holds: the other robots' tracks, and this robot's own ids of tracks that ended
   (a worker coming back into view, or back into the hall). Next to another worker's id
   that explains the track about as well (a coasting own track's, or one reported beside
   it), it mints instead and leaves it to rule 5.
3. **Mint.** A new track that matches nothing gets a new id, a hash of (robot, frame, track)
   into 0..2^31-1, born at this frame.
4. **Let go.** One id on two workers (a robot adopted it for a worker walking close to the
   one it named, or two tracks swapped where same-dressed workers met): when another robot's
   fresh report of our id X does not fit our track, or is confidently paired with another of
   our tracks (below), for ``conflict_frames`` frames running, the robot with the shorter
   claim on X (later ``since``; the larger robot id on a tie) gives X up and re-runs step 2
   for that track, X excluded for a while. A claim runs from the frame the track took X or,
   if later, from the frame it was last found again after coasting ``claim_gap_s`` or
   longer: a robot whose track lost the worker and picked a detection up again next to a
   same-dressed one may hold the other worker now, and one that kept it in view yields to
   it no more.
5. **Merge.** Two robots that first see a worker in the same frame mint two ids for one
   worker. When another robot's fresh report of id Y is confidently paired with our track of
   id X for ``merge_frames`` frames running, close to it, Y is older than X (born earlier;
   the smaller id on a tie), no other own track holds Y, and that robot does not report X as
   well in the same frame (then they are two workers), the track switches to Y. The holder
   of the older id never moves, so the two converge on it.

6. **Revive.** A worker out of every robot's view for longer than a track's gap comes back
   under a new id, often minted (rule 2 will not adopt next to another same-dressed
   worker). When a track's id was minted after an older id went dormant (nobody has
   reported it for ``dormant_frames``, but within ``revive_s``; it named a worker for a
   while and was not merged or given up), that dormant id is the only one that explains the
   track, the track the only young one it explains, and no live id explains the track as
   well, the track takes the dormant id back. The other robots holding the young id then
   merge into it (rule 5: it is older).

**Pairing.** Rules 4 and 5 compare our tracks with another robot's reports of one frame *as
a whole*: a Hungarian assignment of our named tracks to that robot's latest fresh reports,
where a track or a report may also stay unpaired at ``pair_miss_nats``. A pair is confident
when the best assignment without it costs at least ``ambiguity_nats`` more. Two
same-dressed workers a metre apart each fit either report on their own; together, only one
pairing of the two with the two fits well, which is what a per-track comparison misses
(:mod:`swarm.tracking.pairing`).

**Cost.** With 16 robots a frame compares each own track with some 15-20 reports. Every
rule compares a track with a report by :meth:`FleetIds._fits`, and a frame asks for the
same pair several times (the pairings, the let-go rule, the pairings again after a
release): each track's terms, each report's prediction (only once a track passes the
appearance gate with it) and each pair's fit are computed once per frame
(:class:`_FrameTerms`). The pairings read each robot's newest frame of reports from an
index that storing a report keeps up to date, and solve an assignment only where a track
or a report has two candidates. None of this changes a result: a fit is the same
floating-point operations in the same order, and where a pairing skips the assignment its
pairs are the assignment's unique optimum.

**Fresh.** A report counts for rules 4 and 5 while it is at most ``merge_age_frames`` older
than our frame, and as much older again as its robot's newest message reaches us late (that
robot's newest frame heard, reports of nobody too, against the frame before ours; at most
``max_report_lag_s``): a robot on a loaded host or a slow link still takes part, and one that
is heard on time and has stopped reporting a worker is not taken for a late one.

The id survives the robot that minted it: it is just a number that every robot holding a
track of that worker keeps reporting.
"""

from __future__ import annotations

import logging
import math
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from swarm.tracking.pairing import FORBIDDEN as _FORBIDDEN
from swarm.tracking.pairing import Pairing
from swarm.tracking.tracker import GATE_CHI2, Track, mahalanobis2

log = logging.getLogger(__name__)

MAX_FLEET_ID = 2**31 - 1
# Reports waiting for the next own frame: a few seconds of a large fleet's.
MAX_PENDING = 4096


@dataclass(frozen=True)
class TrackReport:
    """One robot's track of one worker in one frame (the per-human part of ``seen``).

    xy, vel (2,) float64, world frame (m, m/s); std_m position std (m); app (3,) mean RGB;
    born: the frame at which the fleet id ``human`` was minted; since: the frame from which
    the reporting robot's claim on that id runs (rule 4: when its track took the id, or when
    the track was last found again after coasting).
    """

    robot: str
    frame: int
    human: int
    born: int
    xy: np.ndarray
    vel: np.ndarray
    std_m: float
    app: np.ndarray
    since: int = 0


@dataclass
class FleetConfig:
    dt_s: float = 0.1
    # Velocity is extrapolated this long; beyond it a report only says "was here".
    extrapolate_s: float = 1.0
    # Growth of a report's position uncertainty with its age (m/s): short-term wander while
    # the velocity holds, then free walking for older reports.
    wander_mps: float = 0.5
    walk_mps: float = 1.3
    # This robot's localisation uncertainty (what its localiser claims): it shifts all of its
    # detections alike, so it adds to every position it shares or compares with another's.
    pose_std_m: float = 0.10
    pose_std_deg: float = 2.0
    # Ids without any report this long are forgotten (a worker who left the hall for longer).
    memory_s: float = 60.0
    gate_chi2: float = GATE_CHI2
    app_sigma: float = 0.1
    app_gate: float = 0.35
    # Merging two ids needs this many consecutive frames of agreement, from reports at most
    # merge_age_frames old, closer than merge_dist_m.
    merge_frames: int = 3
    merge_age_frames: int = 2
    # A robot whose newest message is older than the frame before ours reaches us late (a
    # loaded host, a slow link): its reports' age windows (merge_age_frames, here and in the
    # let-go rule) start that much earlier, by up to this long. Without it, reports 0.2 s
    # late were never fresh and every robot kept its own ids (IDF1 0.99 -> 0.79, agreement
    # 0.98 -> 0.54, 4 robots in different clothes; docs/association.md).
    max_report_lag_s: float = 1.0
    merge_dist_m: float = 1.0
    # Same-dressed workers close together fit more than one id: a new track (or a merge) takes
    # an id only when every other explanation, ids held by our own tracks included, costs at
    # least this much more (nats); otherwise it mints and lets the merge rule settle it.
    ambiguity_nats: float = 2.0
    # Letting go of an id on which another robot disagrees: frames of disagreement needed,
    # and how long the id stays out of that track's reach afterwards.
    conflict_frames: int = 2
    cooldown_frames: int = 20
    # A track found again after coasting this long restarts its claim (``since``) on its id:
    # where same-dressed workers meet, its tracker chose between them blind, and in a
    # conflict the robot that kept the worker in view should win. 0.3 s (two frames missed)
    # against never: IDF1 0.697 -> 0.789 on 16 same-clothes development episodes
    # (docs/association.md); 0.2 s 0.775, 0.4 s 0.780, 1 s 0.761.
    claim_gap_s: float = 0.3
    # Pairing our tracks with another robot's reports (rules 4 and 5): the cost of leaving a
    # track or a report unpaired (nats; a fit costs up to ~15 at the gate, a typical one 2-6).
    pair_miss_nats: float = 10.0
    # Reviving a dormant id (rule 6): an id that named a worker for revive_min_life_frames
    # and that nobody has reported for dormant_frames (but within revive_s) is taken back by
    # the one track, named by an id minted after it vanished (at most revive_window_s ago),
    # that it alone can explain.
    dormant_frames: int = 10
    revive_s: float = 30.0
    revive_window_s: float = 10.0
    revive_min_life_frames: int = 20

    def __post_init__(self) -> None:
        if self.dt_s <= 0 or self.memory_s <= 0 or self.merge_frames < 1:
            raise ValueError("dt_s and memory_s must be positive, merge_frames >= 1")
        if self.max_report_lag_s < 0:
            raise ValueError(f"max_report_lag_s must be >= 0, got {self.max_report_lag_s}")
        if self.claim_gap_s <= 0:
            raise ValueError(f"claim_gap_s must be positive, got {self.claim_gap_s}")
        if self.pair_miss_nats <= 0 or self.ambiguity_nats < 0:
            raise ValueError("pair_miss_nats must be positive, ambiguity_nats >= 0")
        if self.dormant_frames < 1 or self.revive_s < 0 or self.revive_window_s < 0 or \
                self.revive_min_life_frames < 0:
            raise ValueError("dormant_frames >= 1; revive_s, revive_window_s and "
                             "revive_min_life_frames >= 0")


@dataclass
class _Entry:
    born: int
    reports: dict[str, TrackReport]
    # The id this robot merged this one into: never adopted again (the stale entry would
    # otherwise catch the next track near where it was last seen).
    alias: int | None = None
    # The newest frame any robot reported this id at (None: no report yet).
    last: int | None = None

    def __post_init__(self) -> None:
        if self.last is None and self.reports:
            self.last = max(r.frame for r in self.reports.values())

    def latest(self) -> TrackReport | None:
        """The freshest report (the most precise of a frame)."""
        best = None
        for rep in self.reports.values():
            if best is None or (rep.frame, -rep.std_m) > (best.frame, -best.std_m):
                best = rep
        return best


# A track's x, y, P_xx, P_xy, P_yy, pose variance and appearance.
_TrackTerms = tuple[float, float, float, float, float, float, tuple[float, ...]]


class _ReportTerms:
    """A report (kept, so that its id stays its own), its appearance as floats and, once a
    track passes the appearance gate, its prediction (x, y, variance) at the frame."""

    __slots__ = ("app", "pred", "rep")

    def __init__(self, rep: TrackReport) -> None:
        self.rep = rep
        self.app = tuple(rep.app.tolist())
        self.pred: tuple[float, float, float] | None = None


class _FrameTerms:
    """What one frame's fits share, computed once however many rules ask for a pair: per own
    track id its position, covariance, pose variance and appearance as floats; per report its
    appearance and prediction (:class:`_ReportTerms`); per (track id, report) the fit."""

    def __init__(self, frame: int) -> None:
        self.frame = frame
        self.tracks: dict[int, _TrackTerms] = {}
        self.reports: dict[int, _ReportTerms] = {}
        self.fits: dict[tuple[int, int], float | None] = {}


def mint_id(robot: str, frame: int, track: int, salt: int = 0) -> int:
    """A fleet id for a new worker track: a hash into 0..2^31-1 (decimal key chunk)."""
    return zlib.crc32(f"{robot}/{frame}/{track}/{salt}".encode()) & MAX_FLEET_ID


def pose_variance(t: Track, pose_std_m: float, pose_std_deg: float) -> float:
    """Variance (m^2, per axis) that a robot's pose error adds to its track ``t``: the
    position error, and the heading error over the range it saw ``t`` at."""
    rng = t.meas.range_m if t.meas is not None else 0.0
    return pose_std_m ** 2 + (rng * math.radians(pose_std_deg)) ** 2


def shared_std(t: Track, pose_std_m: float, pose_std_deg: float) -> float:
    """The position std a report of own track ``t`` carries: the track's own (its larger
    axis) and the robot's localisation error."""
    a, b, d = float(t.P[0, 0]), float(t.P[0, 1]), float(t.P[1, 1])
    largest = 0.5 * (a + d) + math.sqrt(0.25 * (a - d) ** 2 + b * b)  # 2x2 eigenvalue
    return math.sqrt(largest + pose_variance(t, pose_std_m, pose_std_deg))


class FleetIds:
    """One robot's view of the fleet-wide ids (see the module docstring)."""

    def __init__(self, robot: str, config: FleetConfig | None = None) -> None:
        self.robot = robot
        self.cfg = config or FleetConfig()
        self.held: dict[int, int] = {}  # own track id -> fleet id
        self.since: dict[int, int] = {}  # own track id -> frame it took its fleet id
        self._cooldown: dict[tuple[int, int], int] = {}  # (track, id) -> frame it may return
        self._conflict_runs: dict[tuple[int, str], int] = {}
        self.entries: dict[int, _Entry] = {}
        self._pending: list[TrackReport] = []
        # Per other robot, its newest frame among the stored reports and those of that frame
        # by id: what the pairings read, kept by _store instead of a pass over every entry.
        self._newest: dict[str, tuple[int, dict[int, TrackReport]]] = {}
        # Per other robot, the newest frame it was heard at (reports of nobody too) and those
        # waiting for our next frame: how late its messages reach us (_window_start).
        self._heard: dict[str, int] = {}
        self._pending_heard: dict[str, int] = {}
        self._max_lag_frames = round(self.cfg.max_report_lag_s / self.cfg.dt_s)
        self._merge_runs: dict[tuple[int, int], int] = {}
        self._terms: _FrameTerms | None = None  # during assign() only
        self.minted = 0
        self.adopted = 0
        self.merged = 0
        self.released = 0
        self.ambiguous = 0
        self.revived = 0

    def reset(self) -> None:
        self.held.clear()
        self.since.clear()
        self._cooldown.clear()
        self._conflict_runs.clear()
        self.entries.clear()
        self._pending.clear()
        self._newest.clear()
        self._heard.clear()
        self._pending_heard.clear()
        self._merge_runs.clear()

    def stats(self) -> dict[str, object]:
        """For a peer's ``info``: what it holds and what the rules have done so far."""
        return {"naming": "rules", "held": sorted(self.held.values()),
                "known_ids": len(self.entries), "minted": self.minted,
                "adopted": self.adopted, "merged": self.merged, "released": self.released,
                "ambiguous": self.ambiguous, "revived": self.revived}

    # -- reports in --------------------------------------------------------------------------

    def receive(self, reports: Iterable[TrackReport],
                frames: Mapping[str, int] | None = None) -> None:
        """Other robots' reports; used from the first own frame after theirs. ``frames``:
        the frame of each robot's message they came in, robots that report nobody too (a
        ``seen``'s frame): how late each robot's messages reach us; without it, none is
        taken for late."""
        self._pending.extend(r for r in reports if r.robot != self.robot)
        for robot, f in (frames or {}).items():
            if robot != self.robot and f > self._pending_heard.get(robot, -1):
                self._pending_heard[robot] = int(f)
        # A robot whose own frames stopped (camera gone) still hears the others: keep the
        # newest reports only, or the buffer would grow for as long as it runs.
        if len(self._pending) > MAX_PENDING:
            del self._pending[:len(self._pending) - MAX_PENDING]

    def _apply_pending(self, frame: int) -> None:
        for robot, f in list(self._pending_heard.items()):
            if f < frame:
                del self._pending_heard[robot]
                if f > self._heard.get(robot, -1):
                    self._heard[robot] = f
        keep = []
        for rep in self._pending:
            if rep.frame >= frame:
                keep.append(rep)
                continue
            self._store(rep)
        self._pending = keep

    def _store(self, rep: TrackReport) -> None:
        e = self.entries.get(rep.human)
        if e is None:
            e = self.entries[rep.human] = _Entry(rep.born, {})
        # The oldest birth anyone reports wins: ids are names, the birth ranks them.
        if rep.born < e.born:
            e.born = rep.born
        old = e.reports.get(rep.robot)
        if old is None or rep.frame >= old.frame:
            e.reports[rep.robot] = rep
            if e.last is None or rep.frame > e.last:
                e.last = rep.frame
            if rep.robot != self.robot:
                newest = self._newest.get(rep.robot)
                if newest is None or rep.frame > newest[0]:
                    self._newest[rep.robot] = (rep.frame, {rep.human: rep})
                elif rep.frame == newest[0]:
                    newest[1][rep.human] = rep

    def _forget(self, frame: int) -> None:
        horizon = round(self.cfg.memory_s / self.cfg.dt_s)
        for h in [h for h, e in self.entries.items()
                  if e.last is not None and e.last < frame - horizon]:
            del self.entries[h]

    # -- ids out -----------------------------------------------------------------------------

    def assign(self, frame: int, matched: Sequence[Track], alive: Iterable[Track]
               ) -> tuple[list[int], dict[int, int], list[TrackReport]]:
        """Fleet ids of this frame's ``matched`` tracks (same order).

        ``alive``: every live own track (coasting ones too). Returns the ids, the renames
        {old: new} this frame made (merges), and this robot's reports to share.
        """
        self._terms = _FrameTerms(frame)
        try:
            return self._assign(frame, matched, alive)
        finally:
            self._terms = None

    def _assign(self, frame: int, matched: Sequence[Track], alive: Iterable[Track]
                ) -> tuple[list[int], dict[int, int], list[TrackReport]]:
        self._apply_pending(frame)
        self._forget(frame)
        alive_ids = {t.id for t in alive}
        self.held = {k: v for k, v in self.held.items() if k in alive_ids}
        self.since = {k: v for k, v in self.since.items() if k in self.held}
        self._cooldown = {k: f for k, f in self._cooldown.items() if f > frame}
        regained = round(self.cfg.claim_gap_s / self.cfg.dt_s)
        for t in matched:  # found again after coasting: the claim restarts (FleetConfig)
            if t.id in self.since and t.gap_frames >= regained:
                self.since[t.id] = max(self.since[t.id], frame)
        pairings = self._pairings(frame, matched)
        released = self._release_conflicts(frame, matched, pairings)
        if released:  # the tracks that let go are no longer named: pair the others anew
            pairings = self._pairings(frame, matched)
        renames = self._merge(frame, matched, pairings)
        renames.update(self._revive(frame, matched))
        new = [t for t in matched if t.id not in self.held]
        if new:
            self._adopt_or_mint(frame, new, {self.held[t.id] for t in matched
                                             if t.id in self.held})
        for tid, x in released.items():
            if tid in self.held:
                renames[x] = self.held[tid]
        ids = [self.held[t.id] for t in matched]
        reports = []
        for t, h in zip(matched, ids, strict=True):
            rep = TrackReport(self.robot, frame, h, self.entries[h].born if h in self.entries
                              else frame, t.xy.copy(), t.vel.copy(), self._shared_std(t),
                              t.app.copy(), self.since.get(t.id, frame))
            self._store(rep)
            reports.append(rep)
        return ids, renames, reports

    def _pairings(self, frame: int, matched: Sequence[Track]) -> dict[str, Pairing]:
        """Per other robot, our named tracks paired with its reports of its latest fresh
        frame (see :class:`~swarm.tracking.pairing.Pairing`). A robot none of whose reports
        fits any of our tracks pairs nothing and is left out."""
        cfg = self.cfg
        tracks = [t for t in matched if t.id in self.held]
        if not tracks:
            return {}
        out: dict[str, Pairing] = {}
        track_ids = [t.id for t in tracks]
        terms = self._terms if self._terms is not None and self._terms.frame == frame else \
            _FrameTerms(frame)
        tts = [self._track_terms(t, terms) for t in tracks]
        # Aliased ids too: a robot that has not merged (or revived) yet still reports one,
        # and the merge rule may need to follow it there (its birth decides, not our alias).
        for r in sorted(self._newest):
            last, by_id = self._newest[r]
            if last < self._window_start(r, frame):
                continue
            # As the ids hold them (an id forgotten since takes its reports along).
            reps = [by_id[h] for h in sorted(by_id)
                    if h in self.entries and self.entries[h].reports.get(r) is by_id[h]]
            if not reps:
                continue
            fits = {}
            for j, p in enumerate(reps):  # _fits, written out: this is most of a frame's pairs
                rt = self._report_terms(p, terms)
                for i, tt in enumerate(tts):
                    key = (track_ids[i], id(p))
                    if key not in terms.fits:
                        terms.fits[key] = self._fit(tt, rt, frame)
                    f = terms.fits[key]
                    if f is not None:
                        fits[(i, j)] = f
            if fits:
                out[r] = Pairing(fits, track_ids, reps, cfg.pair_miss_nats, cfg.ambiguity_nats)
        return out

    def _merge(self, frame: int, matched: Sequence[Track],
               pairings: dict[str, Pairing]) -> dict[int, int]:
        cfg = self.cfg
        renames: dict[int, int] = {}
        runs: dict[tuple[int, int], int] = {}
        held_now = set(self.held.values())
        for t in matched:
            x = self.held.get(t.id)
            if x is None:
                continue
            ex = self.entries.get(x)
            bx = ex.born if ex is not None else frame
            for r, pairing in pairings.items():
                rep = pairing.pairs.get(t.id)
                if rep is None:
                    continue
                y = rep.human
                ey = self.entries.get(y)
                if y == x or y in held_now or ey is None:
                    continue
                if (ey.born, y) >= (bx, x):
                    continue  # the other robot moves to ours, not we to its
                # That robot also reports x in the same frame: two workers, not one.
                rx = ex.reports.get(r) if ex is not None else None
                if rx is not None and rx.frame == rep.frame:
                    continue
                if math.dist(self._predict(rep, frame)[0], t.xy) > cfg.merge_dist_m:
                    continue
                if not pairing.sure(t.id):
                    continue
                runs[(t.id, y)] = self._merge_runs.get((t.id, y), 0) + 1
            best = [(self.entries[y].born, y) for (tid, y), n in runs.items()
                    if tid == t.id and n >= cfg.merge_frames]
            if best:
                _, y = min(best)
                renames[x] = y
                self.held[t.id] = y
                self.since[t.id] = frame
                if ex is not None:
                    ex.alias = y
                held_now.discard(x)
                held_now.add(y)
                self.merged += 1
                log.debug("%s: track %d merges fleet id %d into %d at frame %d",
                          self.robot, t.id, x, y, frame)
        self._merge_runs = {k: n for k, n in runs.items() if k[1] not in renames.values()}
        return renames

    def _revive(self, frame: int, matched: Sequence[Track]) -> dict[int, int]:
        """Rule 6: a track whose id was minted after an older id went dormant nearby takes the
        older id back (the worker was out of every robot's view for longer than a track's
        gap). {young id: revived id}."""
        cfg = self.cfg
        held_now = set(self.held.values())
        seen_now = {self.held[t.id] for t in matched if t.id in self.held}
        young = []
        for t in matched:
            y = self.held.get(t.id)
            ey = self.entries.get(y) if y is not None else None
            if ey is not None and ey.alias is None and \
                    frame - ey.born <= round(cfg.revive_window_s / cfg.dt_s):
                young.append((t, y, ey))
        if not young:
            return {}
        oldest = frame - round(cfg.revive_s / cfg.dt_s)
        dormant, live = [], []
        since: dict[str, set[int]] | None = None  # built for the first candidate old enough
        for h, e in self.entries.items():
            rep = e.latest()
            if e.alias is not None or rep is None:
                continue
            last = rep.frame
            if h not in held_now and oldest <= last < frame - cfg.dormant_frames:
                # Only an id that named a worker for a while: the ids that two robots minted
                # at once and merged within a few frames stay behind as short-lived ghosts.
                if last - e.born < cfg.revive_min_life_frames:
                    continue
                if since is None:
                    since = self._since_by_robot()
                if not self._renamed(e, since):
                    dormant.append((h, e, rep))
            elif last >= frame - cfg.dormant_frames:
                live.append((h, e))
        if not dormant:
            return {}
        cost = np.full((len(young), len(dormant)), _FORBIDDEN)
        for i, (t, y, ey) in enumerate(young):
            for j, (h, e, rep) in enumerate(dormant):
                if rep.frame > ey.born or (e.born, h) >= (ey.born, y) or \
                        (t.id, h) in self._cooldown:
                    continue  # it was seen after the young id appeared, or it is younger
                c = self._fits(t, rep, frame)
                if c is not None:
                    cost[i, j] = c
        rows, cols = linear_sum_assignment(cost)
        out: dict[int, int] = {}
        for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
            c = cost[i, j]
            if c >= _FORBIDDEN:
                continue
            # By elimination only: the one dormant id that could be this worker, and this the
            # one young track that could be it (a guess between two would be a coin flip).
            if (np.delete(cost[i], j) < _FORBIDDEN).any() or \
                    (np.delete(cost[:, j], i) < _FORBIDDEN).any():
                continue
            t, y, ey = young[i]
            # A live id (another worker's, or this one's under the young name) that explains
            # the track as well: leave it to the merge rule.
            if any(self._fits_below(t, e, frame, c + cfg.ambiguity_nats)
                   for h, e in live if h != y and h not in seen_now):
                continue
            x = dormant[j][0]
            self.held[t.id] = x
            self.since[t.id] = frame
            ey.alias = x
            out[y] = x
            self.revived += 1
            log.debug("%s: track %d revives fleet id %d (was %d) at frame %d", self.robot, t.id,
                      x, y, frame)
        return out

    def _since_by_robot(self) -> dict[str, set[int]]:
        """Per robot, the frames from which its tracks carry the ids it reports now."""
        since: dict[str, set[int]] = {}
        for e in self.entries.values():
            for r, rep in e.reports.items():
                since.setdefault(r, set()).add(rep.since)
        return since

    def _renamed(self, e: _Entry, since: dict[str, set[int]]) -> bool:
        """Some robot that reported this id went on under another one right after its last
        report of it (a track of that robot carries an id from then): the id was merged or
        given up, not left behind by a worker who walked out of view."""
        span = self.cfg.merge_age_frames + 1
        return any(f in since.get(r, ()) for r, rep in e.reports.items()
                   for f in range(rep.frame + 1, rep.frame + span + 1))

    def _fits_below(self, t: Track, e: _Entry, frame: int, bound: float) -> bool:
        rep = e.latest()
        if rep is None or rep.frame >= frame:
            return False
        c = self._fits(t, rep, frame)
        return c is not None and c < bound

    def _release_conflicts(self, frame: int, matched: Sequence[Track],
                           pairings: dict[str, Pairing]) -> dict[int, int]:
        """Give up ids that a robot with the longer claim reports elsewhere; {track: id}."""
        cfg = self.cfg
        runs: dict[tuple[int, str], int] = {}
        released: dict[int, int] = {}
        for t in matched:
            x = self.held.get(t.id)
            e = self.entries.get(x) if x is not None else None
            if e is None:
                continue
            mine = (self.since.get(t.id, frame), self.robot)
            for r, rep in e.reports.items():
                if r == self.robot or rep.frame < self._window_start(r, frame):
                    continue
                # Elsewhere: it does not fit our track, or it is confidently another one's.
                pairing = pairings.get(r)
                elsewhere = self._fits(t, rep, frame) is None or (pairing is not None and any(
                    tid != t.id and p.human == x and pairing.sure(tid)
                    for tid, p in pairing.pairs.items()))
                if not elsewhere:
                    continue
                n = runs[(t.id, r)] = self._conflict_runs.get((t.id, r), 0) + 1
                if n >= cfg.conflict_frames and mine > (rep.since, r):
                    released[t.id] = x
            if t.id in released:
                del self.held[t.id]
                self.since.pop(t.id, None)
                self._cooldown[(t.id, x)] = frame + cfg.cooldown_frames
                self.released += 1
                log.debug("%s: track %d lets fleet id %d go at frame %d", self.robot, t.id, x,
                          frame)
        self._conflict_runs = {k: n for k, n in runs.items() if k[0] not in released}
        return released

    def _adopt_or_mint(self, frame: int, new: Sequence[Track], seen_now: set[int]) -> None:
        """``seen_now``: the ids of own tracks matched in this frame."""
        held_now = set(self.held.values())
        live = [(h, e) for h, e in self.entries.items() if e.alias is None]
        cands = [(h, e) for h, e in live if h not in held_now]
        # Rivals: ids our coasting tracks hold. A track matched in this frame is another
        # detection, so another worker than the new track's (a same-dressed worker a metre
        # away once made the new track mint here, a fragment the merge rule did not always
        # mend: IDF1 0.820 -> 0.844 and 0.616 -> 0.633 on the development recordings).
        rivals = [(h, e) for h, e in live if h in held_now and h not in seen_now]
        cost = np.full((len(new), len(cands)), _FORBIDDEN)
        rival = np.full((len(new), len(rivals)), _FORBIDDEN)
        for i, t in enumerate(new):
            for table, pool in ((cost, cands), (rival, rivals)):
                for j, (h, e) in enumerate(pool):
                    rep = e.latest()
                    if rep is None or rep.frame >= frame or (t.id, h) in self._cooldown:
                        continue
                    c = self._fits(t, rep, frame)
                    if c is not None:
                        table[i, j] = c
        taken: dict[int, int] = {}
        if cands:
            rows, cols = linear_sum_assignment(cost)
            taken = {int(r): int(k) for r, k in zip(rows, cols, strict=True)
                     if cost[r, k] < _FORBIDDEN}
        margin = self.cfg.ambiguity_nats
        for i, t in enumerate(new):
            self.since[t.id] = frame
            if i in taken:
                j = taken[i]
                y = cands[j][0]
                near = [z for k, (z, _) in enumerate(cands) if k != j and
                        cost[i, k] < cost[i, j] + margin and self._co_reported(y, z)]
                near += [z for k, (z, _) in enumerate(rivals) if rival[i, k] < cost[i, j] + margin]
                if not near:
                    self.held[t.id] = cands[j][0]
                    self.adopted += 1
                    continue
                self.ambiguous += 1
            salt, h = 0, mint_id(self.robot, frame, t.id)
            while h in self.entries:
                salt += 1
                h = mint_id(self.robot, frame, t.id, salt)
            self.entries[h] = _Entry(frame, {})
            self.held[t.id] = h
            self.minted += 1

    def _co_reported(self, y: int, z: int) -> bool:
        """Some robot's latest reports name y and z in one frame: two workers."""
        ey, ez = self.entries.get(y), self.entries.get(z)
        if ey is None or ez is None:
            return False
        return any(r in ez.reports and ez.reports[r].frame == rep.frame
                   for r, rep in ey.reports.items())

    def _window_start(self, robot: str, frame: int) -> int:
        """The oldest frame of ``robot``'s reports that still counts as fresh at ``frame``:
        merge_age_frames back, and as much earlier as its newest message is late (heard
        before the frame before ours; at most max_report_lag_s)."""
        heard = self._heard.get(robot)
        lag = 0 if heard is None else (frame - 1) - heard
        lag = min(max(lag, 0), self._max_lag_frames)
        return frame - self.cfg.merge_age_frames - lag

    def _pose_var(self, t: Track) -> float:
        return pose_variance(t, self.cfg.pose_std_m, self.cfg.pose_std_deg)

    def _shared_std(self, t: Track) -> float:
        return shared_std(t, self.cfg.pose_std_m, self.cfg.pose_std_deg)

    def _predict(self, rep: TrackReport, frame: int) -> tuple[tuple[float, float], float]:
        """Where ``rep``'s worker is expected at ``frame``, and the variance (m^2, per axis)."""
        cfg = self.cfg
        dt = max(0.0, (frame - rep.frame) * cfg.dt_s)
        short = min(dt, cfg.extrapolate_s)
        (x, y), (vx, vy) = rep.xy.tolist(), rep.vel.tolist()  # two values: floats, not numpy
        xy = (x + vx * short, y + vy * short)
        var = rep.std_m ** 2 + (cfg.wander_mps * short) ** 2 + \
            (cfg.walk_mps * max(0.0, dt - cfg.extrapolate_s)) ** 2
        return xy, var

    def _fits(self, t: Track, rep: TrackReport, frame: int) -> float | None:
        r"""Assignment cost of track ``t`` to report ``rep``'s worker, None outside the gates.

        With the report's prediction :math:`\mu, \sigma^2` (:meth:`_predict`), the track's
        position :math:`s`, covariance :math:`P` and pose variance :math:`\sigma_p^2`
        (:meth:`_pose_var`): :math:`S = P + (\sigma^2 + \sigma_p^2) I`,
        :math:`d^2 = (s - \mu)^\top S^{-1} (s - \mu)` and the appearance distance
        :math:`d_a = \lVert a_t - a_r \rVert`; the cost is
        :math:`d^2 / 2 + \log\det S / 2 + (d_a / \sigma_a)^2 / 2`, gated on :math:`d_a` first
        and then :math:`d^2`. Within :meth:`assign` the terms and the cost are kept for the
        frame (:class:`_FrameTerms`)."""
        terms = self._terms
        if terms is None or terms.frame != frame:
            terms = _FrameTerms(frame)  # outside assign(): nothing to share
        key = (t.id, id(rep))
        if key not in terms.fits:
            terms.fits[key] = self._fit(self._track_terms(t, terms),
                                        self._report_terms(rep, terms), frame)
        return terms.fits[key]

    def _track_terms(self, t: Track, terms: _FrameTerms) -> _TrackTerms:
        tt = terms.tracks.get(t.id)
        if tt is None:
            P = t.P
            tt = terms.tracks[t.id] = (float(t.s[0]), float(t.s[1]), float(P[0, 0]),
                                       float(P[0, 1]), float(P[1, 1]), self._pose_var(t),
                                       tuple(t.app.tolist()))
        return tt

    def _report_terms(self, rep: TrackReport, terms: _FrameTerms) -> _ReportTerms:
        rt = terms.reports.get(id(rep))
        if rt is None:
            rt = terms.reports[id(rep)] = _ReportTerms(rep)
        return rt

    def _fit(self, tt: _TrackTerms, rt: _ReportTerms, frame: int) -> float | None:
        """:meth:`_fits` from a track's and a report's terms (the report's prediction only
        for a pair within the appearance gate)."""
        cfg = self.cfg
        sx, sy, pxx, pxy, pyy, pose_var, t_app = tt
        da = math.dist(t_app, rt.app)
        if da > cfg.app_gate:
            return None
        if rt.pred is None:
            (px, py), pvar = self._predict(rt.rep, frame)
            rt.pred = (px, py, pvar)
        x, y, var = rt.pred
        var = var + pose_var
        d2, logdet = mahalanobis2(sx - x, sy - y, pxx + var, pxy, pyy + var)
        if d2 > cfg.gate_chi2:
            return None
        return float(0.5 * d2 + 0.5 * logdet + 0.5 * (da / cfg.app_sigma) ** 2)
