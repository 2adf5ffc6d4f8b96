"""The robot's decision logic, without Zenoh: samples in, messages to publish out.

The node (peer/node.py) owns the Zenoh session and a single loop thread; it hands every
sample and liveliness change to this engine, publishes what lands in ``outbox`` and calls
:meth:`Engine.poll` when the engine's next deadline comes. Everything here runs on that one
thread, so nothing needs a lock, and tests drive it with a fake clock and fake perception.

Per own frame k (see peer/gather.py for the gathering rules):
  decode + check -> publish `seen` (the humans detected; at once, through ``publish_now``)
  -> embed every seen human -> publish embeddings -> gather the other live robots' embeddings
  -> decide each seen human (ego / collective-n) -> publish votes -> gather votes
  -> consensus over own + received votes for every human anyone voted on -> publish
  decisions.
Every message from another robot first passes the Bernoulli drop, then the codec's strict
decoding, then the guard; nothing rejected reaches a model or the consensus.
"""

from __future__ import annotations

import logging
import math
import time
from collections import Counter, deque
from collections.abc import Callable
from typing import Any

import numpy as np

from codec import (
    CodecError,
    DecisionMsg,
    EmbeddingMsg,
    FrameMsg,
    Message,
    VoteMsg,
    decode_frame,
    decode_sample,
    parse_key,
)
from peer import guard as G
from peer.budget import SenderBudget
from peer.config import PeerConfig
from peer.drops import DropInjector
from peer.follow import RESTART as FOLLOW_RESTART
from peer.follow import TAKE as FOLLOW_TAKE
from peer.follow import FrameFollower
from peer.frames import observation_from_msg
from peer.freshness import Freshness
from peer.gather import EMB, SEEN, VOTE, FrameGather, Round
from peer.logs import EventLog
from peer.membership import Membership
from peer.perception import OwnVote, Perception
from peer.prefilter import KeyFilter
from peer.worker_ids import WorkerIds
from swarm.consensus import SimpleVote, consensus
from swarm.detector_spec import detector_kind
from swarm.observation import FrameObservation

log = logging.getLogger("peer.engine")


def percentile(values: list[float] | deque, q: float) -> float | None:
    if not values:
        return None
    return float(np.percentile(np.asarray(values, dtype=np.float64), q))


class Engine:
    def __init__(self, cfg: PeerConfig, perception: Perception, events: EventLog | None = None,
                 *, clock: Callable[[], float] = time.monotonic,
                 wall: Callable[[], float] = time.time) -> None:
        self.cfg = cfg
        self.me = cfg.robot
        self.perception = perception
        self.events = events or EventLog(cfg.robot, json_lines=cfg.log_json)
        self.clock = clock
        self.wall = wall
        self.membership = Membership(cfg.robot, clock)
        self.guard = G.Guard(cfg.robot, is_alive=self.membership.is_alive,
                             stale_frames=cfg.stale_frames, future_frames=cfg.future_frames,
                             log_rate_per_s=cfg.log_rate_per_s, clock=clock)
        self.drops = DropInjector(cfg.drop, cfg.seed, cfg.robot)
        self.gather = FrameGather(deadline_s=cfg.deadline_s, vote_deadline_s=cfg.vote_deadline_s,
                                  grace_s=cfg.grace_s)
        self.budget = SenderBudget(clock)
        # The node calls it from Zenoh's thread and sets its on_spoof (a clone of our id?).
        self.keyfilter = KeyFilter(cfg.robot, cfg.fleet, is_alive=self.membership.is_alive,
                                   budget=self.budget, log_rate_per_s=cfg.log_rate_per_s,
                                   clock=clock)
        self.follower = FrameFollower(stale_frames=cfg.stale_frames,
                                      future_frames=cfg.future_frames)
        self.freshness = Freshness(cfg.late_frames, cfg.deadline_s + cfg.vote_deadline_s)
        self.newest_frame: int | None = None  # newest own frame index taken in (this episode)
        self.outbox: list[Message] = []
        # Set by the node: publish the outbox now (the `seen` message must not wait for the GCN).
        self.publish_now: Callable[[], None] | None = None
        self.started = clock()
        self.last_frame: int | None = None
        self.episodes = 0
        self.frames_received = 0
        self.frames_decided = 0
        self.errors = 0
        self.switches = 0
        self.modes: dict[int, str] = {}
        self.mode_frames: Counter[str] = Counter()
        self.rx: Counter[str] = Counter()
        self.tx: Counter[str] = Counter()
        self.latencies: deque[float] = deque(maxlen=5000)
        self.last_vote: dict[int, dict[str, Any]] = {}
        self._peer_vis: dict[tuple[str, int, int], float] = {}
        self._peer_conf: dict[tuple[str, int], float] = {}
        self.last_decision: dict[int, dict[str, Any]] = {}
        self._own_votes: dict[int, dict[int, OwnVote]] = {}
        self._frame_ts: dict[int, float] = {}
        self._ready_ms: dict[int, float] = {}  # frame publication -> own embeddings sent
        self._rx_ms: dict[int, float] = {}  # frame publication -> frame taken in
        # Tracker and fleet-wide worker ids (peer/worker_ids.py): frames in, fleet ids out.
        self.identity = WorkerIds(cfg.robot, cfg.identity, cfg.naming,
                                  detector_kind(cfg.detector))
        self._rows: dict[int, dict[int, int]] = {}  # frame -> fleet id -> own detection row

    # -- inputs ------------------------------------------------------------------------------
    def on_liveliness(self, key: str, alive: bool) -> None:
        try:
            parsed = parse_key(key)
        except CodecError:
            return
        if parsed.kind != "alive" or parsed.fleet != self.cfg.fleet or parsed.robot == self.me:
            return
        if alive:
            if self.membership.put(parsed.robot):
                self.events.peers(self.membership.peers(), joined=parsed.robot)
        elif self.membership.delete(parsed.robot):
            self.gather.peer_left(parsed.robot)
            self.budget.forget(parsed.robot)
            self.events.peers(self.membership.peers(), left=parsed.robot)
            self._run_steps(self.clock())

    def on_sample(self, key: str, payload: bytes, source: str | None = None,
                  checked: bool = False) -> None:
        """One sample; ``source``: the publisher's Zenoh id from the sample's source info (own
        frames only, peer/follow.py); ``checked``: the key-only checks already ran (in the
        node's Zenoh callback, peer/prefilter.py)."""
        now = self.clock()
        try:
            parsed = parse_key(key)
        except CodecError as exc:
            self.guard.reject(G.KEY, "?", str(exc))
            return
        if parsed.fleet != self.cfg.fleet:
            self.guard.reject(G.KEY, parsed.kind, f"fleet {parsed.fleet!r}")
            return
        try:
            if parsed.kind == "frame":
                if parsed.robot == self.me:
                    self._own_frames([(payload, source)], now)
            elif parsed.kind in (EMB, VOTE, SEEN):
                self._other(parsed.kind, parsed.robot, parsed.human, key, payload, now,
                            checked)
        except Exception:  # a bug must not kill the robot: count, log, go on
            self.errors += 1
            log.exception("%s: error handling %s", self.me, key)

    def on_own_frames(self, batch: list[tuple[bytes, str | None]]) -> None:
        """Own frames that were waiting together (payload, source): the older ones of a
        backlog are dropped as late, the newest decided (peer/freshness.py)."""
        try:
            self._own_frames(batch, self.clock())
        except Exception:
            self.errors += 1
            log.exception("%s: error handling own frames", self.me)

    def poll(self) -> None:
        """Advance rounds whose deadline has passed."""
        self._run_steps(self.clock())

    def next_deadline(self) -> float | None:
        return self.gather.next_deadline(self.clock())

    # -- own frames --------------------------------------------------------------------------
    def _own_frames(self, batch: list[tuple[bytes, str | None]], now: float) -> None:
        taken: list[FrameMsg] = []
        for payload, source in batch:
            try:
                msg = decode_frame(payload)
            except CodecError as exc:
                self.guard.reject(exc.reason, "frame", str(exc))
                continue
            if msg.robot != self.me:
                self.guard.reject(G.MISMATCH, "frame", f"payload robot {msg.robot!r}")
                continue
            f = int(msg.frame)
            verdict = self.follower.judge(f, source, now)
            if verdict == FOLLOW_RESTART:
                self._new_episode(f)
                taken = [msg]
            elif verdict == FOLLOW_TAKE:
                taken.append(msg)
            else:
                self.guard.reject(verdict, "frame", f"own frame {f} (newest {self.follower.last}"
                                  f", source {source or 'anonymous'})")
        if not taken:
            return
        newest = max(int(m.frame) for m in taken)
        self.newest_frame = newest if self.newest_frame is None else max(newest,
                                                                         self.newest_frame)
        self.guard.advance(self.newest_frame)
        for msg in taken:
            f = int(msg.frame)
            if (self.freshness.stale_index(f, self.newest_frame)
                    or self.freshness.frame_late(f, float(msg.ts), self.wall(), now)):
                self.guard.reject(G.LATE, "frame", f"own frame {f}, newest {self.newest_frame}, "
                                  f"{(self.wall() - float(msg.ts)) * 1000:.0f} ms after its ts")
                self._run_steps(now, force_before=f)  # rounds that old are late too
                continue
            self._own_frame(msg, now)

    def _own_frame(self, msg: FrameMsg, now: float) -> None:
        f = int(msg.frame)
        self.frames_received += 1
        self.rx["frame"] += 1
        # A newer own frame ends whatever is still gathering for older ones.
        self._run_steps(now, force_before=f)
        self.last_frame = f
        self._frame_ts[f] = float(msg.ts)
        self._rx_ms[f] = (self.wall() - float(msg.ts)) * 1000.0
        if len(self._frame_ts) > 64:
            for old in sorted(self._frame_ts)[:-32]:
                del self._frame_ts[old]
                self._ready_ms.pop(old, None)
                self._rx_ms.pop(old, None)
        obs = self._identify(f, observation_from_msg(msg))
        try:
            embs = self.perception.embed(obs)
        except Exception:
            self.errors += 1
            log.exception("%s: embedding frame %d failed", self.me, f)
            embs = {}
        ts = self.wall()
        for h in sorted(embs):
            e = embs[h]
            try:
                out = EmbeddingMsg(robot=self.me, human=int(h), frame=f, ts=ts,
                                   emb=np.asarray(e.emb, dtype=np.float32), vis=float(e.vis))
            except CodecError as exc:  # e.g. a NaN from our own model: never publish it
                self.errors += 1
                log.error("%s: own embedding of human %s invalid: %s", self.me, h, exc)
                continue
            self._send(out)
        self._ready_ms[f] = (self.wall() - float(msg.ts)) * 1000.0
        self.gather.start(f, {int(h) for h in embs}, set(self.membership.peers()), now)
        self._run_steps(now)

    def _identify(self, frame: int, obs: FrameObservation) -> FrameObservation:
        """Name the frame's workers fleet-wide and tell the others at once which we see and
        where (so they know what not to wait for, and can associate); returns the frame keyed
        by the fleet ids."""
        try:
            own = self.identity.own_frame(obs, self.wall())
        except Exception:  # e.g. more humans than the wire allows: the others fall back
            self.errors += 1
            log.exception("%s: identifying the workers of frame %d failed", self.me, frame)
            return obs
        self.perception.rename(own.renames)
        for old, new in own.renames.items():
            self.events.merge(frame, old, new)
        self._rows[frame] = own.rows
        if len(self._rows) > 64:
            for old_f in sorted(self._rows)[:-32]:
                del self._rows[old_f]
        self._send(own.seen)
        if self.publish_now is not None:
            try:
                self.publish_now()
            except Exception:
                self.errors += 1
                log.exception("%s: publishing seen of frame %d failed", self.me, frame)
        return own.obs

    def _new_episode(self, f: int) -> None:
        log.info("%s: frame index went back to %d (after %s): new episode", self.me, f,
                 self.last_frame)
        self.episodes += 1
        self.gather.reset()
        self.guard.reset()
        self.budget.reset()
        self.freshness.reset()
        self.newest_frame = None
        self.perception.reset()
        self._own_votes.clear()
        self._frame_ts.clear()
        self._ready_ms.clear()
        self._rx_ms.clear()
        self.identity.reset()
        self._rows.clear()
        self.modes.clear()
        self.last_frame = None

    # -- other robots' messages --------------------------------------------------------------
    def _other(self, kind: str, robot: str, key_human: int | None, key: str, payload: bytes,
               now: float, checked: bool = False) -> None:
        # The injected loss first (where the link would lose it), then the cheap checks from
        # the key alone: a flood must not cost decoding. The node ran both in its callback.
        if not checked and self.keyfilter.check(kind, robot, key_human, key,
                                                self.drops) is not None:
            return
        try:
            msg = decode_sample(key, payload)
        except CodecError as exc:
            self.guard.reject(exc.reason, kind, str(exc))
            return
        # A seen message is per frame, not per human: -1 stands for "no human" in the guard's
        # replay memory.
        h = -1 if kind == SEEN else int(msg.human)
        reason = self.guard.admit(kind, key_robot=robot, msg_robot=msg.robot,
                                  frame=int(msg.frame), human=h)
        if reason is not None:
            return
        f = int(msg.frame)
        if kind == SEEN:
            humans = frozenset(int(x) for x in msg.humans.tolist())
            self.budget.announce(robot, f, humans)
            taken = self.gather.restrict(robot, f, humans)
            if taken:
                self.guard.reject(G.UNANNOUNCED, kind, f"{taken} message(s) of {robot} frame {f} "
                                  "about humans its seen does not name", count=taken)
        else:
            shed = self.budget.admit(kind, robot, f, h)
            if shed is not None:
                self.guard.reject(shed, kind, f"{robot} frame {f} human {h}")
                return
        self.rx[kind] += 1
        if kind == SEEN:
            self.identity.receive(msg)  # where the sender sees whom: for our next frame
        item = msg.emb if kind == EMB else msg.humans.tolist() if kind == SEEN else msg
        if kind == EMB:  # what ranks this peer when more deliver than n_max takes
            _put(self._peer_vis, (robot, f, h), float(msg.vis), PEER_SCORES_KEPT)
        elif kind == VOTE:
            _put(self._peer_conf, (robot, h), float(msg.conf), PEER_SCORES_KEPT)
        self.gather.add(kind, robot, f, h, item, now)
        rnd = self.gather.rounds.get(f)
        if kind == EMB and rnd is not None and rnd.decided and robot in rnd.emb.get(h, {}):
            # After our decision for that frame: too late for it, not for later windows.
            try:
                self.perception.record(f, h, rnd.emb_from(h))
            except Exception:
                self.errors += 1
                log.exception("%s: recording a late embedding failed", self.me)
        self._run_steps(now)

    # -- rounds ------------------------------------------------------------------------------
    def _run_steps(self, now: float, force_before: int | None = None) -> None:
        for _ in range(10_000):  # each step advances a phase: this always ends
            steps = self.gather.ready(now, force_before=force_before)
            if not steps:
                return
            for st in steps:
                if self._round_late(st.round, now):
                    self._drop_round(st.round, now)
                elif st.action == "decide":
                    self._decide(st.round, now)
                else:
                    self._conclude(st.round)

    def _round_late(self, rnd: Round, now: float) -> bool:
        newest = self.newest_frame
        return ((newest is not None and self.freshness.stale_index(rnd.frame, newest))
                or now - rnd.t_start > self.freshness.round_limit_s())

    def _drop_round(self, rnd: Round, now: float) -> None:
        """Too old to decide (or to conclude): no vote, no decision, counted ``late``."""
        self._own_votes.pop(rnd.frame, None)
        self.guard.reject(G.LATE, "frame", f"round of frame {rnd.frame} dropped "
                          f"{(now - rnd.t_start) * 1000:.0f} ms after its frame came "
                          f"(newest {self.newest_frame})")
        self.gather.finish(rnd)

    def _peer_scores(self, frame: int, human: int, others: dict[str, Any]) -> dict[str, float]:
        """Visibility (its embedding's) x confidence (its last vote on the human, 1 before
        any) of each peer that delivered: which n_max - 1 enter the collective input when
        more deliver (swarm.runtime, peer_rule "best")."""
        return {r: self._peer_vis.get((r, frame, human), 0.0)
                * self._peer_conf.get((r, human), 1.0) for r in others}

    def _decide(self, rnd: Round, now: float) -> None:
        votes: dict[int, OwnVote] = {}
        ts = self.wall()
        # Every human anyone reported this frame: unseen ones too, so that the peers'
        # embeddings of frames this robot missed still enter its later windows.
        for h in sorted(rnd.mine | set(rnd.emb)):
            others = rnd.emb_from(h)
            try:
                vote = self.perception.decide(rnd.frame, h, others,
                                              self._peer_scores(rnd.frame, h, others))
                if vote is None:
                    continue
                msg = VoteMsg(robot=self.me, human=h, frame=rnd.frame, ts=ts, pred=int(vote.pred),
                              conf=float(vote.conf), vis=float(vote.vis), mode=vote.mode,
                              probs=np.asarray(vote.probs, dtype=np.float32))
            except Exception:
                self.errors += 1
                log.exception("%s: deciding human %d frame %d failed", self.me, h, rnd.frame)
                continue
            votes[h] = vote
            self._send(msg)
            old = self.modes.get(h)
            if old != vote.mode:
                if old is not None:
                    self.switches += 1
                self.events.mode(h, rnd.frame, old or "none", vote.mode, sorted(others))
            _put(self.modes, h, vote.mode)
            self.mode_frames[vote.mode] += 1
            _put(self.last_vote, h, {"frame": rnd.frame, "pred": int(vote.pred),
                                     "conf": round(float(vote.conf), 4), "mode": vote.mode,
                                     "peers": sorted(others)})
        self._own_votes[rnd.frame] = votes
        rnd.decided = True
        rnd.start_votes(now)

    def _conclude(self, rnd: Round) -> None:
        own = self._own_votes.pop(rnd.frame, {})
        decided = False
        for h in sorted(rnd.vote_humans() | set(own)):
            ballots: list[Any] = []
            voters: list[str] = []
            if h in own:
                v = own[h]
                ballots.append(SimpleVote(int(v.pred), float(v.conf), float(v.vis)))
                voters.append(self.me)
            for j, vm in sorted(rnd.votes_for(h).items()):
                ballots.append(vm)
                voters.append(j)
            if not ballots:
                continue
            res = consensus(ballots)
            mode = own[h].mode if h in own else self.modes.get(h, "ego")
            ts = self.wall()
            frame_ts = self._frame_ts.get(rnd.frame)
            self._send(DecisionMsg(robot=self.me, human=h, frame=rnd.frame, ts=ts,
                                   frame_ts=frame_ts if frame_ts is not None else ts,
                                   pred=res.pred, mode=mode, n=res.n, voters=tuple(voters),
                                   weights=res.weights.astype(np.float32)))
            lat = (ts - frame_ts) * 1000.0 if frame_ts is not None else None
            if not decided and lat is not None and math.isfinite(lat):
                self.latencies.append(lat)
            decided = True
            seen = h in own
            _put(self.last_decision, h, {"frame": rnd.frame, "pred": res.pred, "n": res.n,
                                         "voters": voters, "mode": mode if seen else None})
            self.events.decision(
                human=h, frame=rnd.frame, pred=res.pred, n=res.n, voters=voters, seen=seen,
                det=self._rows.get(rnd.frame, {}).get(h),
                vote=int(own[h].pred) if seen else None,
                conf=round(float(own[h].conf), 4) if seen else None,
                mode=own[h].mode if seen else None,
                live_peers=len(rnd.expected), emb_timeout=rnd.emb_timed_out,
                vote_timeout=rnd.vote_timed_out,
                phase1_ms=round(((rnd.t_emb_done or rnd.t_start) - rnd.t_start) * 1000, 3),
                last_seen_ms=_r(_since(rnd.last_seen, rnd.t_start)),
                last_emb_ms=_r(_since(rnd.last_emb, rnd.t_start)),
                margins_ms=[_r(_ms(rnd.margin_likely_s)), _r(_ms(rnd.margin_unlikely_s))],
                missing=rnd.missing, silent=rnd.silent,
                rx_ms=_r(self._rx_ms.get(rnd.frame)), ready_ms=_r(self._ready_ms.get(rnd.frame)),
                latency_ms=round(lat, 3) if lat is not None else None,
                # A newer own frame was already taken in: this decision came late for 10 Hz.
                after_next=self.newest_frame is not None and self.newest_frame > rnd.frame)
        if decided:
            self.frames_decided += 1
        self.gather.finish(rnd)

    def _send(self, msg: Message) -> None:
        self.outbox.append(msg)
        self.tx[msg.KIND] += 1

    def _margins_ms(self) -> dict[str, float | None]:
        m = self.gather.margins()
        if m is None:
            fixed = self.gather.fixed_grace_s
            return {"mode": "fixed" if fixed is not None else "learning",
                    "grace": _r(_ms(fixed if fixed is not None else self.gather.deadline_s))}
        return {"mode": "adaptive", "likely": _r(_ms(m[0])), "unlikely": _r(_ms(m[1]))}

    def drain(self) -> list[Message]:
        out, self.outbox = self.outbox, []
        return out

    # -- reporting ---------------------------------------------------------------------------
    def rejected_by_reason(self) -> dict[str, int]:
        """The guard's rejections and the key filter's (shed in Zenoh's thread), per reason."""
        out = Counter(self.guard.by_reason)
        out.update(self.keyfilter.snapshot())
        return dict(sorted((k, v) for k, v in out.items() if v))

    def counters(self) -> dict[str, Any]:
        lat = list(self.latencies)
        rejected = self.rejected_by_reason()
        return {
            "frames": self.frames_decided,
            "frames_received": self.frames_received,
            "last_frame": self.last_frame,
            "episodes": self.episodes,
            "rejected": sum(rejected.values()),
            "rejected_by_reason": rejected,
            "dropped": self.drops.total,
            "dropped_by_kind": self.drops.as_dict(),
            "late": self.gather.late,
            "margins_ms": self._margins_ms(),
            "emb_lag_ms": {"p50": _r(_ms(percentile(self.gather.lags, 50))),
                           "p99": _r(_ms(percentile(self.gather.lags, 99)))},
            "errors": self.errors,
            "switches": self.switches,
            "mode_frames": dict(sorted(self.mode_frames.items())),
            "rx": dict(sorted(self.rx.items())),
            "tx": dict(sorted(self.tx.items())),
            "latency_ms": {"p50": _r(percentile(lat, 50)), "p99": _r(percentile(lat, 99)),
                           "n": len(lat)},
        }


MAX_HUMANS_KEPT = 64
# (peer, frame, human) visibilities and (peer, human) confidences: a few frames of a full
# fleet (32 robots x 8 workers x 8 frames).
PEER_SCORES_KEPT = 2048


def _put(table: dict, key: Any, value: Any, limit: int = 0) -> None:
    """Per-human status tables keep the most recently updated humans only (a live robot that
    lies about human ids cannot grow them without bound); ``limit`` (default
    MAX_HUMANS_KEPT) entries at most."""
    table.pop(key, None)
    table[key] = value
    while len(table) > (limit or MAX_HUMANS_KEPT):
        del table[next(iter(table))]


def _ms(x: float | None) -> float | None:
    return None if x is None else x * 1000.0


def _since(t: float | None, t0: float) -> float | None:
    """ms from t0 to t (None if t is)."""
    return None if t is None else (t - t0) * 1000.0


def _r(x: float | None) -> float | None:
    return None if x is None else round(x, 3)
