r"""Fleet-wide worker ids from a fleet tracker that every robot replicates (docs/association.md).

Every robot runs the same second tracker, the *replica*, over the track reports of the whole
fleet, its own included, one frame behind its own camera. Each robot's reports, in the order
of the robots' names, are assigned to the replica's tracks predicted to that frame (the
trackers' gated Hungarian assignment; a report left over starts a track that the next
robots' reports can join); then each track takes all the reports assigned to it as one
measurement (information form: the reports' positions weighted by their inverse variances,
each report isotropic at the std it carries, the sender's localisation error in it). One
worker seen by three robots is one replica track fed by three views, so its position is a
fused one: where one camera places a worker 0.2-0.5 m off along its ray, the replica
resolves two same-dressed workers 0.3 m apart, which is what telling them apart for a whole
episode takes (the position-only bound of ``swarm eval association``). One update per track
and frame, not per report: with 16 robots a frame brings some 15-20 reports.

Replica tracks carry names (a fleet id and the frame it was minted). Robots that received the
same reports hold identical replicas, so they name alike; under loss the replicas differ a
little, and these rules pull the names back together:

1. **Own detections.** A detection takes the name of the replica track it is assigned to,
   the replica predicted on to the current frame (the same gated assignment, on the own
   track's position, appearance and velocity). Unassigned: the name its own track got in the
   replica last frame; a new own track takes the name of the nearest free replica track of
   its appearance within ``adopt_chi2``, else the one remembered name (an ended replica
   track's, kept ``memory_s``) its worker could have walked from since, else a new one is
   minted. A name is never on two detections.
2. **Birth.** A replica track born from a report takes the report's name, unless another
   replica track holds it (two workers would share it); then it gets a fresh name that every
   replica given the same report derives alike.
3. **Majority.** A replica track takes the name carried by most of the *other* robots'
   reports assigned to it, once more of them carry it than its own for ``majority_frames``
   frames running. The track that held that name takes the old one: names are exchanged,
   never duplicated.
4. **Older name.** A report assigned to a track carrying an older name (minted earlier; the
   smaller id on a tie) that no other replica track holds moves the track to it after
   ``older_frames`` such reports: two robots that minted at once converge on the older id.
5. **Duplicates.** Two replica tracks that stay close for ``duplicate_frames`` frames and
   were never fed by the same robot in one frame are one worker: the younger-named goes.

A report that arrives after its frame was taken is taken with the next frame, its position
carried on by its velocity (at most ``extrapolate_s``) and its uncertainty grown: a slow
link still takes part. Of one robot, only its newest frame counts.

The rules (:mod:`swarm.tracking.fleet`) remain for ablation (``--naming rules``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from swarm.tracking.fleet import MAX_PENDING, TrackReport, mint_id, shared_std
from swarm.tracking.measure import PersonMeasurement, Point
from swarm.tracking.tracker import (
    FORBIDDEN,
    PersonTracker,
    Track,
    TrackerConfig,
    assign,
    mahalanobis2,
)


@dataclass
class ReplicaConfig:
    dt_s: float = 0.1
    # The replica's white-acceleration density (m^2/s^3) and coasting: with reports of
    # several robots a frame a track is well fed, and a smooth model carries two
    # same-dressed workers through a meeting. Density 2 and 2 s (the per-robot trackers')
    # gave half of the gain over the rules (docs/association.md).
    accel_density: float = 0.5
    max_gap_s: float = 6.0
    # Both assignments (reports to replica tracks, own detections to them) also weigh the
    # velocity the sender's tracker estimated against the replica track's: where two
    # same-dressed workers meet, position fits both and the direction of walking tells them
    # apart. 1 m/s: IDF1 0.807 -> 0.848, 0.826 -> 0.850, 0.854 -> 0.883 on three sets of 48
    # same-clothes development episodes (0.5 m/s in the replica alone: no gain); 0: off.
    velocity_sigma_mps: float = 1.0
    # Rule 1: a new own track adopts the nearest free replica track within this squared
    # Mahalanobis distance, the replica's uncertainty grown by wander_mps per second unseen.
    adopt_chi2: float = 9.0
    wander_mps: float = 0.5
    # Rule 1 for a worker back after every replica lost it (out of the hall, or out of every
    # view longer than max_gap_s): the name of an ended replica track is remembered this
    # long, and taken back by the one new track its worker could have walked to since.
    memory_s: float = 60.0
    walk_mps: float = 1.3
    # Appearance gate (mean-RGB distance, as the trackers') of both assignments and rule 1.
    app_gate: float = 0.35
    # A late report's position is carried on by its velocity this long at most.
    extrapolate_s: float = 1.0
    # Reports this much older than the replica's frame are dropped.
    max_report_lag_s: float = 1.0
    # Rule 3 and rule 4: frames of evidence before a name moves.
    majority_frames: int = 3
    older_frames: int = 2
    # Rule 5: frames two replica tracks stay within duplicate_chi2 of each other.
    duplicate_frames: int = 5
    duplicate_chi2: float = 4.0
    # This robot's localisation uncertainty, added to every position it shares.
    pose_std_m: float = 0.10
    pose_std_deg: float = 2.0

    def __post_init__(self) -> None:
        if self.dt_s <= 0 or self.max_gap_s < 0 or self.accel_density <= 0:
            raise ValueError("dt_s and accel_density must be positive, max_gap_s >= 0")
        if min(self.majority_frames, self.older_frames, self.duplicate_frames) < 1:
            raise ValueError("majority_frames, older_frames and duplicate_frames must be >= 1")
        if self.velocity_sigma_mps < 0:
            raise ValueError(f"velocity_sigma_mps must be >= 0, got {self.velocity_sigma_mps}")
        if self.memory_s < 0 or self.walk_mps <= 0 or self.app_gate <= 0:
            raise ValueError("memory_s >= 0; walk_mps and app_gate positive")
        if self.adopt_chi2 <= 0 or self.duplicate_chi2 <= 0 or self.wander_mps < 0 or \
                self.extrapolate_s < 0 or self.max_report_lag_s < 0:
            raise ValueError("adopt_chi2 and duplicate_chi2 positive; wander_mps, "
                             "extrapolate_s and max_report_lag_s >= 0")

    def tracker(self) -> TrackerConfig:
        return TrackerConfig(dt_s=self.dt_s, accel_density=self.accel_density,
                             max_gap_s=self.max_gap_s, app_gate=self.app_gate)


@dataclass
class _Name:
    """A replica track's name and the evidence for moving it (rules 3 and 4)."""

    human: int
    born: int
    older: dict[tuple[int, int], int] = field(default_factory=dict)  # (born, human) -> reports
    majority: tuple[tuple[int, int], int] | None = None  # ((human, born), frames running)

    @property
    def key(self) -> tuple[int, int]:
        return self.human, self.born


@dataclass(frozen=True)
class _Dormant:
    """The name of an ended replica track, where and how its worker was last seen."""

    born: int
    xy: tuple[float, float]
    var: float  # position variance then (m^2, the larger axis)
    app: tuple[float, ...]
    last: int


class _Fed(NamedTuple):
    """One report as the replica took it: the report and the replica track it went to."""

    rep: TrackReport
    track: Track


def _point(local: int, xy: np.ndarray, var: float, app: np.ndarray) -> PersonMeasurement:
    """A position measurement isotropic at variance ``var`` (m^2), not tied to a frame row."""
    return PersonMeasurement(row=-1, local=local, xy=xy, cov=np.array([[var, 0.0], [0.0, var]]),
                             app=app, range_m=0.0, conf=1.0)


def _fused(points: Sequence[Point]) -> Point:
    """Isotropic measurements of one worker in one frame as one (information form; the
    appearance of the first)."""
    if len(points) == 1:
        return points[0]
    w = [1.0 / p[2] for p in points]
    total = sum(w)
    x = y = 0.0
    for wi, p in zip(w, points, strict=True):
        x, y = x + wi * p[0], y + wi * p[1]
    return x / total, y / total, 1.0 / total, 0.0, 1.0 / total, points[0][5]


class FleetReplica:
    """One robot's replica of the fleet tracker and the names it gives (module docstring).

    Drop-in for :class:`~swarm.tracking.fleet.FleetIds`: ``receive`` the others' reports,
    ``assign`` this robot's matched tracks a frame.
    """

    def __init__(self, robot: str, config: ReplicaConfig | None = None) -> None:
        self.robot = robot
        self.cfg = config or ReplicaConfig()
        self.replica = PersonTracker(self.cfg.tracker())
        # The replica's tracks predicted on to the own frame to name it, (from, to, {track
        # id: (state, covariance)}): the replica stays a frame behind, and its next step
        # predicts the same (from a frame that has not moved since).
        self._ahead: tuple[int, int, dict[int, tuple[np.ndarray, np.ndarray]]] | None = None
        self.names: dict[int, _Name] = {}  # replica track id -> name
        self.dormant: dict[int, _Dormant] = {}  # fleet id of an ended replica track -> it
        self.held: dict[int, int] = {}  # own track id -> fleet id used this frame
        self._own_replica: dict[int, tuple[int, int]] = {}  # own track -> replica name
        self._pending: list[TrackReport] = []
        self._taken: dict[str, int] = {}  # robot -> newest frame of its taken reports
        self._own_track_of: dict[tuple[int, int], int] = {}  # (frame, fleet id) -> own track
        self._close_runs: dict[tuple[int, int], int] = {}
        self._frame: int | None = None  # the replica's newest frame
        self.minted = self.adopted = self.revived = self.exchanged = self.converged = 0
        self.fresh = self.merged = self.late = self.dropped = 0

    def reset(self) -> None:
        self.replica.reset()
        for d in (self.names, self.dormant, self.held, self._own_replica, self._taken,
                  self._own_track_of, self._close_runs):
            d.clear()
        self._pending.clear()
        self._frame = None
        self._ahead = None

    def stats(self) -> dict[str, object]:
        """For a peer's ``info``: what it holds and what the rules have done so far."""
        return {"naming": "replica", "held": sorted(self.held.values()),
                "replica_tracks": len(self.replica.tracks), "minted": self.minted,
                "adopted": self.adopted, "revived": self.revived,
                "dormant": len(self.dormant), "exchanged": self.exchanged,
                "converged": self.converged, "fresh": self.fresh, "merged": self.merged,
                "late": self.late, "dropped": self.dropped}

    # -- reports in --------------------------------------------------------------------------

    def receive(self, reports: Iterable[TrackReport],
                frames: Mapping[str, int] | None = None) -> None:
        """Other robots' reports (any frame): taken by the replica from the next own frame.
        ``frames`` is accepted for :class:`~swarm.tracking.fleet.FleetIds`' signature; a
        replica needs only the reports' own frames."""
        self._pending.extend(r for r in reports if r.robot != self.robot)
        if len(self._pending) > MAX_PENDING:  # a robot whose own frames stopped
            self.dropped += len(self._pending) - MAX_PENDING
            del self._pending[:len(self._pending) - MAX_PENDING]

    # -- the replica ---------------------------------------------------------------------------

    def _measure(self, rep: TrackReport, frame: int) -> Point:
        """``rep`` as a measurement at ``frame`` (later than its own if it came late)."""
        dt = (frame - rep.frame) * self.cfg.dt_s
        short = min(dt, self.cfg.extrapolate_s)
        # Isotropic at the report's larger axis, not the track's ray-shaped covariance: a
        # report is a filtered state, correlated with the same robot's report a frame before,
        # and fusing the thin shape as if independent made the replica overconfident (IDF1
        # 0.816 -> 0.772 on 48 same-clothes development episodes; docs/association.md).
        v = rep.std_m ** 2 + (self.cfg.wander_mps * dt) ** 2
        x, y = rep.xy.tolist()
        if short > 0:
            vx, vy = rep.vel.tolist()
            x, y = x + vx * short, y + vy * short
        return x, y, v, 0.0, v, rep.app.tolist()

    def _step(self, frame: int) -> None:
        """The replica takes every robot's newest reports of frames before ``frame``."""
        upto = frame - 1
        if self._frame is not None and upto <= self._frame:
            return
        lag = round(self.cfg.max_report_lag_s / self.cfg.dt_s)
        newest: dict[str, int] = {}
        for rep in self._pending:
            if rep.frame <= upto and rep.frame > self._taken.get(rep.robot, -1):
                newest[rep.robot] = max(newest.get(rep.robot, -1), rep.frame)
        batch: dict[str, list[TrackReport]] = {}
        keep: list[TrackReport] = []
        for rep in self._pending:
            if rep.frame > upto:
                keep.append(rep)
            elif rep.frame == newest.get(rep.robot) and upto - rep.frame <= lag:
                batch.setdefault(rep.robot, []).append(rep)
            else:
                self.dropped += 1
        self._pending = keep
        prev, self._frame = self._frame, upto
        # Predicted every frame, reports or not: the naming predicts one frame on from here.
        # (With nobody reporting, tracks still end: a worker gone from every view for longer
        # than max_gap_s is remembered, not kept as a track that any new one could match.)
        if batch or self.replica.tracks:
            ahead = self._ahead
            known = ahead[2] if ahead is not None and ahead[:2] == (prev, upto) else None
            self.replica.predict(upto, known)
        self._ahead = None
        fed: list[_Fed] = []
        fuse: dict[int, tuple[Track, list[Point]]] = {}
        robots = sorted(batch)
        reps_of = {r: sorted(batch[r], key=lambda rep: rep.human) for r in robots}
        flat = [rep for r in robots for rep in reps_of[r]]
        meas = [self._measure(rep, upto) for rep in flat]
        vels = [rep.vel for rep in flat]
        # The tracks do not move until every robot's reports are assigned (one fused update
        # each, below): one cost matrix for all the reports, and rows for the tracks born on
        # the way (a worker first seen by this frame's reports, which later robots join).
        tracks0 = list(self.replica.tracks)
        costs0 = self._costs(tracks0, meas, vels)
        born: list[Track] = []
        start = 0
        for robot in robots:
            reps = reps_of[robot]
            cols = slice(start, start + len(reps))
            start += len(reps)
            self._taken[robot] = reps[0].frame
            if reps[0].frame < upto and robot != self.robot:
                self.late += len(reps)
            c = costs0[:, cols]
            if born:
                c = np.vstack([c, self._costs(born, meas[cols], vels[cols])])
            rows = tracks0 + born
            got: dict[int, Track] = {}
            for ti, mi in assign(c):
                t = rows[ti]
                got[mi] = t
                fuse.setdefault(t.id, (t, []))[1].append(meas[cols.start + mi])
            for mi, rep in enumerate(reps):
                if mi not in got:
                    x, y, v = meas[cols.start + mi][:3]
                    got[mi] = self.replica.birth(upto, _point(rep.human, np.array([x, y]), v,
                                                              rep.app))
                    born.append(got[mi])
            for mi, rep in enumerate(reps):
                fed.append(_Fed(rep, got[mi]))
                self._name_fed(rep, got[mi], upto)
        for t, ms in fuse.values():
            self.replica.correct_point(upto, t, _fused(ms))
        for t in self.replica.prune(upto):
            n = self.names.pop(t.id, None)
            if n is not None:
                self.dormant[n.human] = _Dormant(n.born, (float(t.s[0]), float(t.s[1])),
                                                 t.pos_std_m ** 2, tuple(t.app.tolist()),
                                                 t.last)
        live = {n.human for n in self.names.values()}
        memory = round(self.cfg.memory_s / self.cfg.dt_s)
        self.dormant = {h: d for h, d in self.dormant.items()
                        if h not in live and upto - d.last <= memory}
        self._majority(upto, fed)
        gone = self._duplicates(upto, fed)
        for f in fed:
            if f.rep.robot != self.robot:
                continue
            own = self._own_track_of.get((f.rep.frame, f.rep.human))
            t = gone.get(f.track.id, f.track)
            if own is not None and t.id in self.names:
                self._own_replica[own] = self.names[t.id].key
        self._own_track_of = {k: v for k, v in self._own_track_of.items() if k[0] > upto}

    def _costs(self, tracks: Sequence[Track], meas: Sequence[Point],
               vels: Sequence[np.ndarray]) -> np.ndarray:
        """The trackers' assignment costs of ``meas`` to ``tracks`` with a velocity term:
        ``vels`` are the velocities the measurements' senders estimated (m/s)."""
        c = self.replica.point_costs(meas, tracks)
        sig2 = self.cfg.velocity_sigma_mps ** 2
        if sig2 > 0 and c.size:
            vs = [v.tolist() for v in vels]
            for i, t in enumerate(tracks):
                tvx, tvy = t.s[2:].tolist()
                for j, (vx, vy) in enumerate(vs):
                    if c[i, j] < FORBIDDEN:
                        dx, dy = vx - tvx, vy - tvy
                        c[i, j] += 0.5 * (dx * dx + dy * dy) / sig2
        return c

    def _holder(self, human: int, other_than: int) -> int | None:
        for tid, n in self.names.items():
            if n.human == human and tid != other_than:
                return tid
        return None

    def _name_fed(self, rep: TrackReport, t: Track, frame: int) -> None:
        """Rules 2 and 4 for one report the replica just took."""
        n = self.names.get(t.id)
        if n is None:
            if self._holder(rep.human, t.id) is None:
                self.names[t.id] = _Name(rep.human, rep.born)
            else:  # rule 2: that name is another worker's here
                self.names[t.id] = _Name(mint_id(rep.robot, frame, rep.human, salt=1), frame)
                self.fresh += 1
            return
        if (rep.born, rep.human) < (n.born, n.human) and self._holder(rep.human, t.id) is None:
            k = (rep.born, rep.human)
            n.older[k] = n.older.get(k, 0) + 1
            if n.older[k] >= self.cfg.older_frames:
                self.names[t.id] = _Name(rep.human, rep.born)
                self.converged += 1

    def _majority(self, frame: int, fed: Sequence[_Fed]) -> None:
        """Rule 3 over the tracks the other robots' reports went to this frame."""
        votes: dict[int, dict[tuple[int, int], int]] = {}
        for f in fed:
            if f.rep.robot == self.robot or f.track.id not in self.names:
                continue
            v = votes.setdefault(f.track.id, {})
            v[(f.rep.human, f.rep.born)] = v.get((f.rep.human, f.rep.born), 0) + 1
        for tid, count in votes.items():
            n = self.names.get(tid)
            if n is None:
                continue
            mine = count.get(n.key, 0)
            # Most reports; on a tie the older name.
            top, c = max(count.items(), key=lambda kv: (kv[1], -kv[0][1]))
            if top != n.key and c > mine:
                run = n.majority[1] + 1 if n.majority is not None and n.majority[0] == top \
                    else 1
                n.majority = (top, run)
            else:
                n.majority = None
            if n.majority is not None and n.majority[1] >= self.cfg.majority_frames:
                other = self._holder(top[0], tid)
                if other is not None:  # exchange: the holder takes our old name
                    self.names[other] = _Name(n.human, n.born)
                self.names[tid] = _Name(*top)
                self.exchanged += 1

    def _duplicates(self, frame: int, fed: Sequence[_Fed]) -> dict[int, Track]:
        """Rule 5; returns {dropped replica track id: the track kept}."""
        by_robot: dict[int, set[str]] = {}
        for f in fed:
            by_robot.setdefault(f.track.id, set()).add(f.rep.robot)
        live = [(t, t.s[:2].tolist(), t.P[:2, :2].tolist()) for t in self.replica.tracks
                if t.id in self.names and t.last == frame]
        gone: dict[int, Track] = {}
        runs: dict[tuple[int, int], int] = {}
        for i, (a, (ax, ay), ((axx, axy), (_, ayy))) in enumerate(live):
            for b, (bx, by), ((bxx, bxy), (_, byy)) in live[i + 1:]:
                if a.id in gone or b.id in gone:
                    continue
                d2, _ = mahalanobis2(ax - bx, ay - by, axx + bxx, axy + bxy, ayy + byy)
                close = d2 < self.cfg.duplicate_chi2 and \
                    not (by_robot.get(a.id, set()) & by_robot.get(b.id, set()))
                key = (a.id, b.id)
                runs[key] = self._close_runs.get(key, 0) + 1 if close else 0
                if runs[key] >= self.cfg.duplicate_frames:
                    na, nb = self.names[a.id], self.names[b.id]
                    keep, drop = (a, b) if (na.born, na.human) <= (nb.born, nb.human) \
                        else (b, a)
                    gone[drop.id] = keep
                    self.merged += 1
        self._close_runs = {k: n for k, n in runs.items() if n}
        if gone:
            self.replica.tracks = [t for t in self.replica.tracks if t.id not in gone]
            for tid in gone:
                del self.names[tid]
        return gone

    # -- ids out -----------------------------------------------------------------------------

    def _predicted(self, frame: int) -> list[tuple[Track, _Name]]:
        """Named replica tracks predicted on to ``frame`` (copies: the replica stays put)."""
        tr = self.replica
        base = self._frame if self._frame is not None else frame - 1
        steps = max(1, frame - base)
        out = []
        states: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for t in tr.tracks:
            n = self.names.get(t.id)
            if n is None:
                continue
            s, P = states[t.id] = tr.ahead(t.s, t.P, steps)
            out.append((Track(t.id, s, P, t.app, t.born, t.last), n))
        self._ahead = (base, base + steps, states)
        return out

    def assign(self, frame: int, matched: Sequence[Track], alive: Iterable[Track]
               ) -> tuple[list[int], dict[int, int], list[TrackReport]]:
        """Fleet ids of this frame's ``matched`` own tracks (same order), the renames
        {old: new} of own tracks whose id moved (exchanges included: apply them at once),
        and this robot's reports to share."""
        self._step(frame)
        alive_ids = {t.id for t in alive}
        self._own_replica = {k: v for k, v in self._own_replica.items() if k in alive_ids}
        stds = [shared_std(t, self.cfg.pose_std_m, self.cfg.pose_std_deg) for t in matched]
        meas: list[Point] = [(*t.xy.tolist(), s * s, 0.0, s * s, t.app.tolist())
                             for t, s in zip(matched, stds, strict=True)]
        predicted = self._predicted(frame)
        peek: dict[int, tuple[int, int]] = {}
        if predicted and meas:
            pairs = assign(self._costs([t for t, _ in predicted], meas,
                                       [t.vel for t in matched]))
            peek = {mi: predicted[ti][1].key for ti, mi in pairs}
        used = {peek[i] for i in peek}
        names: list[tuple[int, int]] = []
        for i, t in enumerate(matched):
            name = peek.get(i)
            if name is None:
                name = self._own_replica.get(t.id)
                if name is None or name in used:
                    name = self._adopt(t, stds[i], frame, predicted, used)
                if name is None or name in used:
                    name = (mint_id(self.robot, frame, t.id), frame)
                    self.minted += 1
                used.add(name)
            names.append(name)
        renames: dict[int, int] = {}
        held: dict[int, int] = {}
        for t, (h, _) in zip(matched, names, strict=True):
            old = self.held.get(t.id)
            if old is not None and old != h:
                renames[old] = h
            held[t.id] = h
        for tid, h in self.held.items():  # coasting own tracks keep their last id
            if tid in alive_ids and tid not in held:
                held[tid] = h
        self.held = held
        reports = []
        for t, (h, born), std in zip(matched, names, stds, strict=True):
            rep = TrackReport(self.robot, frame, h, born, t.xy.copy(), t.vel.copy(), std,
                              t.app.copy(), born)
            reports.append(rep)
            self._own_track_of[(frame, h)] = t.id
        self._pending.extend(reports)  # ours reach our replica always
        return [h for h, _ in names], renames, reports

    def _adopt(self, t: Track, std: float, frame: int,
               predicted: Sequence[tuple[Track, _Name]], used: set[tuple[int, int]]
               ) -> tuple[int, int] | None:
        """Rule 1 for a new own track: the nearest free replica track of its appearance, if
        close enough; else the one remembered name its worker could have walked from."""
        cfg = self.cfg
        app = t.app.tolist()
        x, y = float(t.s[0]), float(t.s[1])
        best = None
        for r, n in predicted:
            if n.key in used or math.dist(app, r.app.tolist()) > cfg.app_gate:
                continue
            unseen_s = (frame - r.last) * cfg.dt_s
            v = std ** 2 + (cfg.wander_mps * unseen_s) ** 2
            d2, _ = mahalanobis2(x - float(r.s[0]), y - float(r.s[1]), float(r.P[0, 0]) + v,
                                 float(r.P[0, 1]), float(r.P[1, 1]) + v)
            if d2 < cfg.adopt_chi2 and (best is None or d2 < best[0]):
                best = (d2, n.key)
        if best is not None:
            self.adopted += 1
            return best[1]
        taken = {h for h, _ in used}
        fits = []
        for h, d in self.dormant.items():
            if h in taken or math.dist(app, d.app) > cfg.app_gate:
                continue
            v = std ** 2 + d.var + (cfg.walk_mps * (frame - d.last) * cfg.dt_s) ** 2
            if ((x - d.xy[0]) ** 2 + (y - d.xy[1]) ** 2) / v < cfg.adopt_chi2:
                fits.append((h, d.born))
        if len(fits) != 1:  # none, or two workers it could be: a new name
            return None
        self.revived += 1
        return fits[0]
