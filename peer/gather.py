"""Per-frame collection of the other robots' embeddings and votes, with deadlines.

A robot's work on frame k runs in two gathering phases:

1. **embeddings**: from the moment its own frame k arrives (and is embedded) it waits for the
   other *live* robots' embeddings (membership snapshot taken then) of the humans it sees;
   then it decides (ego or collective-n) and votes;
2. **votes**: it waits for the votes of the robots expected to vote; then it runs the
   consensus.

**Announced peers.** Every robot publishes a small ``seen`` message (docs/wire.md) as soon as
its frame arrives, before its GCN runs: the humans it sees in that frame. Once peer j's
``seen`` for frame k is here, phase 1 waits for exactly the embeddings j announced of humans
we see too (nothing we need: j is not waited for at all), and phase 2 for j's votes on every
human it announced (none: j is not expected to vote). An announced message that does not come
was lost or is slow: it is waited for like a *likely* one below (fixed: to the deadline;
adaptive: the likely margin).

**Silent peers** (no ``seen`` for frame k: lost, late, or a tool that never sends it). A robot
that does not see a human sends nothing for it, and a lost message never comes, so silence
cannot be told from delay; the waits are bounded in two ways.

* **Fixed** (``grace`` given, e.g. ``--grace-ms``): a peer that delivered (or announced) a
  human in the previous round (*likely*: sight changes slowly) is waited for up to
  ``deadline``, any other live peer up to ``grace`` after our own frame; in phase 2 every
  expected voter up to ``vote_deadline``. With ``grace == deadline`` every live peer is
  waited for to the deadline: with no loss, exactly what an in-process run computes.
* **Adaptive** (default): robots process one frame at the same time, so their messages of a
  round arrive close together. A pending peer is waited for until a margin after the latest
  embedding arrival of the round (or our own start / vote): a *likely* one for
  ``1.5 x p99(lag) + 1 ms``, lag being how long after our own frame the peers' embeddings
  have been arriving (late ones included), the others for the *straggle* margin
  ``1.5 x p95(spread) + 0.5 ms``, spread being last minus first arrival among the peers in a
  round (the spread of the lags until enough such rounds were seen). Both within [1-2 ms,
  deadline]; until ten lags have been seen, the fixed rule with ``grace = deadline`` applies.

With no previous round (first frame, or a peer joined since) every live silent peer counts as
likely. When we see nobody, "delivered" means any embedding of that peer for the frame.
Phase 2 expects a vote from every announced peer that sees someone, and from every silent
peer heard (on each human it embedded; an embedding that comes late still announces a vote)
or that voted in the previous round (its embedding may have been lost); with no voter to
expect, no vote yet and some peer silent, the adaptive rule still gives a robot that just came
into view a likely margin to vote. The vote deadline counts from the later of our vote and the
phase-1 deadline (a peer may still be gathering until then); a voter whose vote would be our
only one for a human (we do not see it, nobody else voted) is waited for to that deadline.
Everything that arrives before a phase ends is used.

Messages for a frame whose own frame has not arrived yet are buffered (bounded by the guard's
future window and by ``max_pending``); messages for a round already finished count as late
(an embedding is late once phase 1 is over; a ``seen`` or a vote only once the round is).
Nothing here touches Zenoh or a clock of its own: the caller passes ``now``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

EMB = "embedding"
VOTE = "vote"
SEEN = "seen"  # payload: the frozenset of humans the robot announced
PHASE_EMB = "emb"
PHASE_VOTE = "vote"
PHASE_DONE = "done"
ANY = -1  # key of `likely` for "any human" (used when this robot sees nobody)
VOTED = -2  # key of `likely` for "voted on any human" (phase 2)


@dataclass
class Round:
    frame: int
    t_start: float
    expected: set[str]  # other live robots when the round started (shrinks when one leaves)
    mine: set[int]  # humans this robot sees in this frame
    deadline: float  # hard end of phase 1
    grace_deadline: float  # fixed mode: end of the wait for peers not likely to deliver
    vote_deadline_s: float
    # human (or ANY, VOTED) -> peers likely to deliver it; None: every expected peer is likely
    likely: dict[int, set[str]] | None = None
    # Adaptive margins after the latest arrival (None: fixed mode).
    margin_likely_s: float | None = None
    margin_unlikely_s: float | None = None
    emb: dict[int, dict[str, Any]] = field(default_factory=dict)  # human -> robot -> payload
    votes: dict[int, dict[str, Any]] = field(default_factory=dict)
    heard: set[str] = field(default_factory=set)  # robots that sent an embedding for this frame
    seen: dict[str, frozenset[int]] = field(default_factory=dict)  # robot -> humans announced
    last_seen: float | None = None  # latest `seen` arrival (diagnostics)
    arrivals: dict[str, float] = field(default_factory=dict)  # robot -> first embedding
    last_emb: float | None = None  # latest embedding arrival in phase 1
    last_vote: float | None = None  # latest vote arrival
    phase: str = PHASE_EMB
    emb_timed_out: bool = False  # phase 1 ended at the hard deadline
    vote_timed_out: bool = False  # phase 2 ended with an expected vote missing
    missing: list[str] = field(default_factory=list)  # expected peers given up in phase 1
    silent: list[str] = field(default_factory=list)  # expected peers with no `seen` by then
    t_emb_done: float | None = None
    vote_deadline: float | None = None
    prev_voters: set[str] = field(default_factory=set)  # voted in the previous round
    decided: bool = False  # the caller has run its decision for this frame
    spread_taken: bool = False

    @property
    def adaptive(self) -> bool:
        return self.margin_likely_s is not None and self.margin_unlikely_s is not None

    # -- adding ------------------------------------------------------------------------------
    def add(self, kind: str, robot: str, human: int, payload: Any,
            now: float | None = None) -> None:
        t = self.t_start if now is None else max(now, self.t_start)
        if kind == SEEN:
            self.seen[robot] = frozenset(int(h) for h in payload)
            self.last_seen = t if self.last_seen is None else max(self.last_seen, t)
            return
        if kind == EMB:
            if robot not in self.arrivals:
                self.arrivals[robot] = t
            if self.phase == PHASE_EMB:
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

    def is_likely(self, robot: str, key: int) -> bool:
        return self.likely is None or robot in self.likely.get(key, ())

    def _keys(self) -> list[int]:
        return sorted(self.mine) if self.mine else [ANY]

    # -- phase 1 -----------------------------------------------------------------------------
    def _emb_limit(self, likely: bool) -> float:
        """Until when a pending peer (likely or not) is waited for in phase 1."""
        if not self.adaptive:
            return self.deadline if likely else self.grace_deadline
        anchor = self.t_start if self.last_emb is None else self.last_emb
        m = self.margin_likely_s if likely else self.margin_unlikely_s
        return min(self.deadline, anchor + m)  # type: ignore[operator]

    def pending(self) -> list[tuple[str, bool]]:
        """(peer, likely) for every expected peer that has not delivered what we need."""
        out = []
        for j in sorted(self.expected):
            if j in self.seen:
                # Announced: exactly the embeddings of humans we see too, nothing else.
                if any(j not in self.emb.get(h, {}) for h in self.seen[j] & self.mine):
                    out.append((j, True))
                continue
            lk = False
            missing = False
            for k in self._keys():
                got = self.heard if k == ANY else self.emb.get(k, {})
                if j not in got:
                    missing = True
                    lk = lk or self.is_likely(j, k)
            if missing:
                out.append((j, lk))
        return out

    def waiting_for(self, now: float) -> set[str]:
        """Expected peers phase 1 still waits for at ``now``."""
        return {j for j, lk in self.pending() if now < self._emb_limit(lk)}

    def emb_complete(self, now: float) -> bool:
        return not self.waiting_for(now)

    # -- phase 2 -----------------------------------------------------------------------------
    def start_votes(self, now: float) -> None:
        """Phase 1 is over: the caller has voted; from now on wait for the peers' votes."""
        self.phase = PHASE_VOTE
        self.t_emb_done = now
        self.missing = [j for j, _ in self.pending()]
        self.silent = sorted(self.expected - set(self.seen))
        # The peers may spend up to their own phase-1 deadline before voting: count from the
        # later of that and now.
        self.vote_deadline = max(now, self.deadline) + self.vote_deadline_s
        self.prev_voters = self.likely.get(VOTED, set()) if self.likely is not None else set()

    @property
    def voters(self) -> set[str]:
        """Whose votes phase 2 waits for, among the expected: announced peers that see
        someone; silent peers heard (so far, late ones too) or that voted last round."""
        announced = {j for j in self.expected if self.seen.get(j)}
        silent = self.expected - set(self.seen)
        return announced | (silent & (self.heard | self.prev_voters))

    def _vote_pending(self) -> list[tuple[str, str]]:
        """(voter, how) for every expected voter whose votes are incomplete; how: "only" (its
        votes are all we could get for some human: we do not see it, nobody else voted),
        "heard" (it announced or embedded this round) or "prev" (it only voted last round)."""
        out = []
        for j in sorted(self.voters):
            known = self.humans_of(j)
            # A peer that voted last round but was not heard this one: wait for one vote.
            if known and all(j in self.votes.get(h, {}) for h in known):
                continue
            if j in self.heard or j in self.seen:
                only = any(h not in self.mine and not self.votes.get(h) for h in known)
                out.append((j, "only" if only else "heard"))
            else:
                out.append((j, "prev"))
        return out

    def _vote_limit(self, how: str) -> float:
        assert self.vote_deadline is not None and self.t_emb_done is not None
        if not self.adaptive or how == "only":
            # Without its vote we would have no decision at all: give it the whole deadline
            # (it may still be gathering, up to its own phase-1 deadline).
            return self.vote_deadline
        anchor = self.t_emb_done if self.last_vote is None else max(self.last_vote,
                                                                   self.t_emb_done)
        m = self.margin_likely_s if how == "heard" else self.margin_unlikely_s
        return min(self.vote_deadline, anchor + m)  # type: ignore[operator]

    def _anyone_limit(self) -> float | None:
        """Adaptive: with nobody to wait for and no vote yet (we saw nobody and heard nobody),
        give a robot that just came into view a likely margin to vote."""
        if (not self.adaptive or self.voters or any(self.votes.values())
                or self.expected <= set(self.seen)):
            return None
        assert self.vote_deadline is not None and self.t_emb_done is not None
        return min(self.vote_deadline, self.t_emb_done + self.margin_likely_s)  # type: ignore

    def vote_waiting_for(self, now: float) -> set[str]:
        out = {j for j, how in self._vote_pending() if now < self._vote_limit(how)}
        anyone = self._anyone_limit()
        if anyone is not None and now < anyone:
            out.add("*")
        return out

    def vote_complete(self, now: float | None = None) -> bool:
        if now is None:
            return not self._vote_pending()
        return not self.vote_waiting_for(now)

    # -- timing ------------------------------------------------------------------------------
    def next_wake(self, now: float) -> float | None:
        """The next moment at which this round's state can change without a message."""
        if self.phase == PHASE_EMB:
            ts = [self._emb_limit(lk) for _, lk in self.pending()]
        elif self.phase == PHASE_VOTE:
            ts = [self._vote_limit(how) for _, how in self._vote_pending()]
            anyone = self._anyone_limit()
            if anyone is not None:
                ts.append(anyone)
        else:
            return None
        future = [t for t in ts if t > now]
        return min(future) if future else None

    def arrival_spread(self) -> float | None:
        """Last minus first arrival among the peers that delivered during phase 1."""
        end = self.t_emb_done if self.t_emb_done is not None else float("inf")
        ts = [t for t in self.arrivals.values() if t <= end]
        return max(ts) - min(ts) if len(ts) >= 2 else None

    def emb_from(self, human: int) -> dict[str, Any]:
        return dict(self.emb.get(int(human), {}))

    def votes_for(self, human: int) -> dict[str, Any]:
        return dict(self.votes.get(int(human), {}))

    def vote_humans(self) -> set[int]:
        """Humans with a consensus to run: those we see and those others voted on."""
        return set(self.mine) | {h for h, by in self.votes.items() if by}

    def delivered(self) -> dict[int, set[str]]:
        """What the next round takes as `likely`: per human (ANY, VOTED) who delivered."""
        out = {h: set(by) for h, by in self.emb.items()}
        for j, hs in self.seen.items():
            for h in hs:
                out.setdefault(h, set()).add(j)
        sighted = {j for j, hs in self.seen.items() if hs}
        out[ANY] = self.heard | sighted
        out[VOTED] = {j for by in self.votes.values() for j in by} | sighted
        return out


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
            if rnd.phase == PHASE_DONE or (kind == EMB and rnd.phase == PHASE_VOTE):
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
        if rnd is not None and rnd.phase != PHASE_DONE:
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
            if rnd.phase == PHASE_EMB:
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
            elif rnd.phase == PHASE_VOTE:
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
        rnd.phase = PHASE_DONE
        self.done.append(rnd.frame)
        while len(self.done) > self.keep_done:
            self.rounds.pop(self.done.pop(0), None)
