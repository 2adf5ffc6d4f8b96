"""One robot's rounds: for each own frame, gather the peers' embeddings, vote, gather their
votes, conclude. Read one round from the first message to the decision:

1. Our frame k arrives and is embedded: :meth:`FrameGather.start` opens a :class:`Round` in
   state ``GATHERING_EMBEDDINGS``. It expects every peer alive then; messages of frame k that
   came before our frame (buffered) join it.
2. A peer's ``seen`` (docs/wire.md; the humans it sees in k, sent before its GCN runs) says
   exactly what to wait for from it: its embeddings of the humans we see too (none: it is
   not waited for), and later its votes. A peer with no ``seen`` yet is *silent* (lost, late,
   or a tool that never sends one): silence cannot be told from delay, so a silent peer is
   waited for long only if it is *likely* to deliver (it did in the previous round: sight
   changes slowly; with no previous round, or a peer set changed since, every peer is).
3. :meth:`FrameGather.ready` returns "decide" once nobody is waited for any more (how long one
   peer is waited for: :func:`wait_until`, the one rule). The caller decides (ego or
   collective-n), votes and calls :meth:`Round.start_votes`: state ``GATHERING_VOTES``.
4. Votes are expected from announced peers that see someone and from silent peers heard this
   round (an embedding that comes late still announces a vote) or that voted last round.
   "conclude" once nobody is waited for; the caller runs the consensus and ``finish``es the
   round: state ``DONE``.

Everything that arrives before a state ends is used. An embedding after phase 1, or anything
after ``DONE``, counts as late; a ``seen`` in phase 2 is not (it names the votes to wait for).
Messages of a frame whose own frame has not come yet are buffered (bounded by the guard's
future window and by ``max_pending``). Nothing here touches Zenoh or a clock: the caller
passes ``now``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from enum import Enum, StrEnum
from typing import Any

import numpy as np

EMB = "embedding"
VOTE = "vote"
SEEN = "seen"  # payload: the frozenset of humans the robot announced


class State(StrEnum):
    """Where a round is; a ``str`` so that it reads as its short name in logs."""

    GATHERING_EMBEDDINGS = "emb"
    GATHERING_VOTES = "vote"
    DONE = "done"


class Why(Enum):
    """Why a peer is still waited for; it sets how long (:func:`wait_until`)."""

    LIKELY = "likely"      # phase 1: announced, or silent but delivered last round
    UNLIKELY = "unlikely"  # phase 1: silent and did not deliver last round
    HEARD = "heard"        # phase 2: announced or embedded this round
    ONLY = "only"          # phase 2: its vote would be our only one for some human
    PREV = "prev"          # phase 2: silent, only voted last round
    ANYONE = "anyone"      # phase 2, adaptive: no voter known, no vote yet, someone silent


def wait_until(rnd: Round, why: Why) -> float:
    """Until when ``rnd`` waits for a peer pending for reason ``why``.

    Fixed mode (``--grace-ms`` given)::

        phase 1:  LIKELY   -> t_start + deadline_s            (rnd.deadline)
                  UNLIKELY -> t_start + grace_s               (rnd.grace_deadline)
        phase 2:  any      -> vote_end = max(t_emb_done, rnd.deadline) + vote_deadline_s

    Adaptive mode (the default), a margin after the latest arrival, never past the hard end::

        phase 1:  min(rnd.deadline, a1 + m)    a1 = latest embedding arrival (t_start if none)
        phase 2:  ONLY   -> vote_end
                  HEARD, PREV -> min(vote_end, a2 + m)   a2 = max(t_emb_done, latest vote)
                  ANYONE -> min(vote_end, t_emb_done + m_likely)

        m = m_likely for LIKELY, HEARD; m_unlikely for UNLIKELY, PREV
        m_likely   = clamp(1.5 p99(lag) + 1 ms, grace_min, deadline_s)
        m_unlikely = clamp(1.5 p95(spread) + 0.5 ms, 1 ms, m_likely)

    lag: how long after our own frame the peers' embeddings arrive; spread: last minus first
    arrival among the peers of a round (:meth:`FrameGather.margins`). The vote end counts from
    the phase-1 deadline at least, as a peer may still be gathering until then; an ONLY voter
    gets the whole of it, without its vote we would have no decision for that human.
    """
    if why in (Why.LIKELY, Why.UNLIKELY):
        if not rnd.adaptive:
            return rnd.deadline if why is Why.LIKELY else rnd.grace_deadline
        anchor = rnd.t_start if rnd.last_emb is None else rnd.last_emb
        m = rnd.margin_likely_s if why is Why.LIKELY else rnd.margin_unlikely_s
        return min(rnd.deadline, anchor + m)  # type: ignore[operator]
    assert rnd.vote_deadline is not None and rnd.t_emb_done is not None
    if not rnd.adaptive or why is Why.ONLY:
        return rnd.vote_deadline
    if why is Why.ANYONE:
        return min(rnd.vote_deadline, rnd.t_emb_done + rnd.margin_likely_s)  # type: ignore
    anchor = rnd.t_emb_done if rnd.last_vote is None else max(rnd.last_vote, rnd.t_emb_done)
    m = rnd.margin_likely_s if why is Why.HEARD else rnd.margin_unlikely_s
    return min(rnd.vote_deadline, anchor + m)  # type: ignore[operator]


@dataclass(frozen=True)
class Delivered:
    """Who delivered what in one round: the next round's *likely* peers."""

    humans: dict[int, set[str]]  # human -> peers that embedded or announced it
    anyone: set[str]             # peers heard or sighted (the key when we see nobody)
    voted: set[str]              # peers that voted, or sighted someone

    def likely(self, robot: str, human: int | None) -> bool:
        """``robot`` delivered ``human`` (None: anything) last round."""
        return robot in (self.anyone if human is None else self.humans.get(human, ()))


@dataclass
class Round:
    """The state of one frame's gathering (module doc, steps 1-4)."""

    frame: int
    t_start: float
    expected: set[str]  # other live robots when the round started (shrinks when one leaves)
    mine: set[int]  # humans this robot sees in this frame
    deadline: float  # hard end of phase 1
    grace_deadline: float  # fixed mode: end of the wait for peers not likely to deliver
    vote_deadline_s: float
    # What the previous round delivered; None: every expected peer is likely.
    likely: Delivered | None = None
    # Adaptive margins after the latest arrival (None: fixed mode).
    margin_likely_s: float | None = None
    margin_unlikely_s: float | None = None
    state: State = State.GATHERING_EMBEDDINGS
    # What came: human -> robot -> payload; robots heard; robot -> humans announced.
    emb: dict[int, dict[str, Any]] = field(default_factory=dict)
    votes: dict[int, dict[str, Any]] = field(default_factory=dict)
    heard: set[str] = field(default_factory=set)
    seen: dict[str, frozenset[int]] = field(default_factory=dict)
    # When it came: robot -> first embedding; the latest of each kind.
    arrivals: dict[str, float] = field(default_factory=dict)
    last_seen: float | None = None  # (diagnostics)
    last_emb: float | None = None  # in phase 1 only
    last_vote: float | None = None
    # Set by start_votes: the end of phase 1 and what it left.
    t_emb_done: float | None = None
    vote_deadline: float | None = None
    prev_voters: set[str] = field(default_factory=set)  # voted in the previous round
    missing: list[str] = field(default_factory=list)  # expected peers given up in phase 1
    silent: list[str] = field(default_factory=list)  # expected peers with no `seen` by then
    emb_timed_out: bool = False  # phase 1 ended at the hard deadline
    vote_timed_out: bool = False  # phase 2 ended with an expected vote missing
    decided: bool = False  # the caller has run its decision for this frame
    spread_taken: bool = False
    # Who is waited for and why, computed once per change: the caller asks after every
    # sample (ready) and again for the next wake-up, each a pass over every peer.
    _waits: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def changed(self) -> None:
        """What came or who is expected changed: the waits are computed again."""
        self._waits.clear()

    @property
    def adaptive(self) -> bool:
        return self.margin_likely_s is not None and self.margin_unlikely_s is not None

    # -- what came ---------------------------------------------------------------------------
    def add(self, kind: str, robot: str, human: int, payload: Any,
            now: float | None = None) -> None:
        self.changed()
        t = self.t_start if now is None else max(now, self.t_start)
        if kind == SEEN:
            self.seen[robot] = frozenset(int(h) for h in payload)
            self.last_seen = t if self.last_seen is None else max(self.last_seen, t)
            return
        if kind == EMB:
            if robot not in self.arrivals:
                self.arrivals[robot] = t
            if self.state is State.GATHERING_EMBEDDINGS:
                self.last_emb = t if self.last_emb is None else max(self.last_emb, t)
            self.heard.add(robot)
            self.emb.setdefault(int(human), {})[robot] = payload
        else:
            self.last_vote = t if self.last_vote is None else max(self.last_vote, t)
            self.votes.setdefault(int(human), {})[robot] = payload

    def humans_of(self, robot: str) -> set[int]:
        """The humans ``robot`` is known to see this frame (it announced, embedded or voted
        on them)."""
        known = set(self.seen.get(robot, ()))
        known |= {h for h, by in self.emb.items() if robot in by}
        known |= {h for h, by in self.votes.items() if robot in by}
        return known

    def is_likely(self, robot: str, human: int | None) -> bool:
        return self.likely is None or self.likely.likely(robot, human)

    # -- phase 1: embeddings -----------------------------------------------------------------
    def pending(self) -> list[tuple[str, bool]]:
        """(peer, likely) for every expected peer that has not delivered what we need."""
        cached = self._waits.get("pending")
        if cached is None:
            cached = self._waits["pending"] = self._pending()
        return cached

    def _pending(self) -> list[tuple[str, bool]]:
        out = []
        for j in sorted(self.expected):
            if j in self.seen:
                # Announced: exactly the embeddings of humans we see too, nothing else.
                if any(j not in self.emb.get(h, {}) for h in self.seen[j] & self.mine):
                    out.append((j, True))
                continue
            # Silent: every human we see (we see nobody: any embedding of this frame).
            keys: list[int | None] = sorted(self.mine) if self.mine else [None]
            lacking = [k for k in keys
                       if j not in (self.heard if k is None else self.emb.get(k, {}))]
            if lacking:
                out.append((j, any(self.is_likely(j, k) for k in lacking)))
        return out

    def _emb_waits(self) -> list[tuple[str, Why]]:
        return [(j, Why.LIKELY if lk else Why.UNLIKELY) for j, lk in self.pending()]

    def waiting_for(self, now: float) -> set[str]:
        """Expected peers phase 1 still waits for at ``now``."""
        return {j for j, why in self._emb_waits() if now < wait_until(self, why)}

    def emb_complete(self, now: float) -> bool:
        return not self.waiting_for(now)

    # -- phase 2: votes ----------------------------------------------------------------------
    def start_votes(self, now: float) -> None:
        """Phase 1 is over: the caller has voted; from now on wait for the peers' votes."""
        self.state = State.GATHERING_VOTES
        self.t_emb_done = now
        self.missing = [j for j, _ in self.pending()]
        self.silent = sorted(self.expected - set(self.seen))
        self.vote_deadline = max(now, self.deadline) + self.vote_deadline_s
        self.prev_voters = set(self.likely.voted) if self.likely is not None else set()
        self.changed()

    @property
    def voters(self) -> set[str]:
        """Whose votes phase 2 waits for, among the expected: announced peers that see
        someone; silent peers heard (so far, late ones too) or that voted last round."""
        announced = {j for j in self.expected if self.seen.get(j)}
        silent = self.expected - set(self.seen)
        return announced | (silent & (self.heard | self.prev_voters))

    def _vote_waits(self) -> list[tuple[str, Why]]:
        """(voter, why) for every expected voter whose votes are incomplete, and ("*",
        ANYONE) when the adaptive rule gives a robot that just came into view a chance."""
        cached = self._waits.get("vote")
        if cached is None:
            cached = self._waits["vote"] = self._vote_waits_now()
        return cached

    def _vote_waits_now(self) -> list[tuple[str, Why]]:
        out = []
        for j in sorted(self.voters):
            known = self.humans_of(j)
            # A peer that voted last round but was not heard this one: wait for one vote.
            if known and all(j in self.votes.get(h, {}) for h in known):
                continue
            if j in self.heard or j in self.seen:
                only = any(h not in self.mine and not self.votes.get(h) for h in known)
                out.append((j, Why.ONLY if only else Why.HEARD))
            else:
                out.append((j, Why.PREV))
        if (self.adaptive and not self.voters and not any(self.votes.values())
                and not self.expected <= set(self.seen)):
            out.append(("*", Why.ANYONE))
        return out

    def vote_waiting_for(self, now: float) -> set[str]:
        return {j for j, why in self._vote_waits() if now < wait_until(self, why)}

    def vote_complete(self, now: float | None = None) -> bool:
        """No vote waited for at ``now``; without ``now``: every expected vote is here."""
        if now is None:
            return not any(why is not Why.ANYONE for _, why in self._vote_waits())
        return not self.vote_waiting_for(now)

    # -- timing ------------------------------------------------------------------------------
    def next_wake(self, now: float) -> float | None:
        """The next moment at which this round's state can change without a message."""
        if self.state is State.DONE:
            return None
        wakes = self._waits.get("wakes")
        if wakes is None:
            waits = (self._emb_waits() if self.state is State.GATHERING_EMBEDDINGS
                     else self._vote_waits())
            wakes = self._waits["wakes"] = sorted(wait_until(self, why) for _, why in waits)
        return next((t for t in wakes if t > now), None)

    def arrival_spread(self) -> float | None:
        """Last minus first arrival among the peers that delivered during phase 1."""
        end = self.t_emb_done if self.t_emb_done is not None else float("inf")
        ts = [t for t in self.arrivals.values() if t <= end]
        return max(ts) - min(ts) if len(ts) >= 2 else None

    # -- what the caller reads ---------------------------------------------------------------
    def emb_from(self, human: int) -> dict[str, Any]:
        return dict(self.emb.get(int(human), {}))

    def votes_for(self, human: int) -> dict[str, Any]:
        return dict(self.votes.get(int(human), {}))

    def vote_humans(self) -> set[int]:
        """Humans with a consensus to run: those we see and those others voted on."""
        return set(self.mine) | {h for h, by in self.votes.items() if by}

    def delivered(self) -> Delivered:
        """What the next round takes as ``likely``."""
        humans = {h: set(by) for h, by in self.emb.items()}
        for j, hs in self.seen.items():
            for h in hs:
                humans.setdefault(h, set()).add(j)
        sighted = {j for j, hs in self.seen.items() if hs}
        return Delivered(humans=humans, anyone=self.heard | sighted,
                         voted={j for by in self.votes.values() for j in by} | sighted)


@dataclass
class Step:
    """What the caller must do now for one round: decide (after phase 1) or conclude."""

    action: str  # "decide" | "conclude"
    round: Round


class FrameGather:
    """The rounds of one robot. Callers: ``start`` a round per own frame, ``add`` admitted
    messages, and loop on ``ready``: for each "decide" step decide and call
    ``round.start_votes(now)``, for each "conclude" step run the consensus and ``finish``."""

    MIN_LAGS = 10
    MIN_SPREADS = 5

    def __init__(self, *, deadline_s: float, vote_deadline_s: float,
                 grace_s: float | None = None, grace_min_s: float = 0.002,
                 max_pending: int = 64, keep_done: int = 8) -> None:
        self.deadline_s = deadline_s
        self.vote_deadline_s = vote_deadline_s
        # None: adaptive (see the module doc); a number: fixed.
        self.fixed_grace_s = None if grace_s is None else min(grace_s, deadline_s)
        self.grace_min_s = min(grace_min_s, deadline_s)
        self.max_pending = max_pending
        self.keep_done = keep_done
        self.rounds: dict[int, Round] = {}
        # frame -> list of (kind, robot, human, payload) that came before our own frame
        self.pending: dict[int, list[tuple[str, str, int, Any]]] = {}
        self.done: list[int] = []
        self.late = 0
        self.newest: int | None = None
        self.lags: deque[float] = deque(maxlen=400)
        self.spreads: deque[float] = deque(maxlen=200)
        self._margins: tuple[float, float] | None = None
        self._margins_age = 0

    # -- adaptive margins --------------------------------------------------------------------
    def margins(self) -> tuple[float, float] | None:
        """(likely, unlikely) margins in s; None in fixed mode or before enough data."""
        if self.fixed_grace_s is not None:
            return None
        if len(self.lags) < self.MIN_LAGS:
            return None
        if self._margins is None or self._margins_age >= 10:
            lags = np.fromiter(self.lags, float)
            lag99 = float(np.percentile(lags, 99))
            if len(self.spreads) >= self.MIN_SPREADS:
                spread95 = float(np.percentile(np.fromiter(self.spreads, float), 95))
            else:  # few rounds with two peers yet: the spread of the lags stands in
                spread95 = float(np.percentile(lags, 95) - np.percentile(lags, 5))
            likely = min(self.deadline_s, max(self.grace_min_s, 1.5 * lag99 + 0.001))
            unlikely = min(likely, max(0.001, 1.5 * spread95 + 0.0005))
            self._margins = (likely, unlikely)
            self._margins_age = 0
        self._margins_age += 1
        return self._margins

    @property
    def grace_s(self) -> float:
        """The fixed grace, or the current likely margin (deadline until known)."""
        if self.fixed_grace_s is not None:
            return self.fixed_grace_s
        m = self.margins()
        return self.deadline_s if m is None else m[0]

    def reset(self) -> None:
        self.rounds.clear()
        self.pending.clear()
        self.done.clear()
        self.newest = None

    # -- inputs ------------------------------------------------------------------------------
    def start(self, frame: int, mine: set[int], peers: set[str], now: float) -> Round:
        """Our own frame ``frame`` arrived (and was embedded): open its round."""
        prev = max((f for f in self.rounds if f < frame), default=None)
        likely = None
        if prev is not None and frame - prev <= 2:
            p = self.rounds[prev]
            # A peer set that changed since then says nothing about the new ones: wait for them.
            likely = p.delivered() if set(peers) <= p.expected else None
        m = self.margins()
        grace = self.fixed_grace_s if self.fixed_grace_s is not None else self.deadline_s
        rnd = Round(frame=frame, t_start=now, expected=set(peers), mine=set(mine),
                    deadline=now + self.deadline_s, grace_deadline=now + grace,
                    vote_deadline_s=self.vote_deadline_s, likely=likely,
                    margin_likely_s=None if m is None else m[0],
                    margin_unlikely_s=None if m is None else m[1])
        for kind, robot, human, payload in self.pending.pop(frame, []):
            rnd.add(kind, robot, human, payload)
            if kind == EMB:
                self.lags.append(0.0)
        self.rounds[frame] = rnd
        self.newest = frame if self.newest is None else max(self.newest, frame)
        for f in [f for f in self.pending if f < frame]:
            del self.pending[f]
        return rnd

    def add(self, kind: str, robot: str, frame: int, human: int, payload: Any,
            now: float | None = None) -> bool:
        """An admitted message of another robot. False when it came too late to matter."""
        rnd = self.rounds.get(frame)
        if rnd is not None and kind == EMB and now is not None and robot not in rnd.arrivals:
            self.lags.append(max(0.0, now - rnd.t_start))
        if rnd is not None:
            if rnd.state is State.DONE or (kind == EMB and rnd.state is State.GATHERING_VOTES):
                # Too late for this round's decision; an embedding is still kept: it tells who
                # saw whom (next round's `likely`), and the caller may record it for later
                # windows. A `seen` in phase 2 is not late: it names the votes to wait for.
                if kind == EMB:
                    rnd.add(kind, robot, human, payload, now)
                self.late += 1
                return False
            rnd.add(kind, robot, human, payload, now)
            return True
        if self.newest is not None and frame <= self.newest:
            self.late += 1  # a frame we never had, or finished and forgot
            return False
        buf = self.pending.setdefault(frame, [])
        if len(buf) >= self.max_pending:
            return False
        buf.append((kind, robot, human, payload))
        if len(self.pending) > self.max_pending:
            del self.pending[min(self.pending)]
        return True

    def restrict(self, robot: str, frame: int, humans: frozenset[int]) -> int:
        """``robot``'s ``seen`` of ``frame`` names ``humans``: take back what it sent of that
        frame about anyone else (admitted before the ``seen`` came: the budget, peer/budget.py,
        could not tell yet). Returns how many messages were taken back."""
        n = 0
        buf = self.pending.get(frame)
        if buf:
            keep = [it for it in buf if not (it[1] == robot and it[0] != SEEN
                                            and it[2] not in humans)]
            n += len(buf) - len(keep)
            self.pending[frame] = keep
        rnd = self.rounds.get(frame)
        if rnd is not None and rnd.state is not State.DONE:
            rnd.changed()
            for table in (rnd.emb, rnd.votes):
                for h in [h for h, by in table.items() if robot in by and h not in humans]:
                    del table[h][robot]
                    n += 1
                    if not table[h]:
                        del table[h]
        return n

    def peer_left(self, robot: str) -> None:
        for rnd in self.rounds.values():
            rnd.expected.discard(robot)
            rnd.changed()

    # -- progress ----------------------------------------------------------------------------
    def next_deadline(self, now: float) -> float | None:
        """When ``ready`` must be called next even if no message comes (None: never)."""
        ds = [t for t in (rnd.next_wake(now) for rnd in self.rounds.values()) if t is not None]
        return min(ds) if ds else None

    def ready(self, now: float, *, force_before: int | None = None) -> list[Step]:
        """Rounds whose phase just ended, oldest first. ``force_before``: end every phase of
        rounds older than that frame now (a newer own frame arrived)."""
        steps: list[Step] = []
        for frame in sorted(self.rounds):
            rnd = self.rounds[frame]
            forced = force_before is not None and frame < force_before
            if rnd.state is State.GATHERING_EMBEDDINGS:
                complete = rnd.emb_complete(now)
                if complete or forced or now >= rnd.deadline:
                    # Timed out: ended by the hard deadline (or a newer frame) with an expected
                    # peer still missing; peers given up after a margin are only `missing`.
                    rnd.emb_timed_out = bool(rnd.pending()) and (
                        now >= rnd.deadline or (forced and not complete))
                    steps.append(Step("decide", rnd))
                else:
                    # Keep decisions in frame order: a younger round waits for this one.
                    break
            elif rnd.state is State.GATHERING_VOTES:
                if not rnd.spread_taken:
                    rnd.spread_taken = True
                    spread = rnd.arrival_spread()
                    if spread is not None:
                        self.spreads.append(spread)
                if (rnd.vote_complete(now) or forced or
                        (rnd.vote_deadline is not None and now >= rnd.vote_deadline)):
                    rnd.vote_timed_out = not rnd.vote_complete()
                    steps.append(Step("conclude", rnd))
        return steps

    def finish(self, rnd: Round) -> None:
        rnd.state = State.DONE
        self.done.append(rnd.frame)
        while len(self.done) > self.keep_done:
            self.rounds.pop(self.done.pop(0), None)
