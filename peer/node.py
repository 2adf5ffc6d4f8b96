"""The robot peer process: one Zenoh session, one loop thread, the engine in between.

Zenoh delivers samples, liveliness changes and queries on its own threads. Our callbacks put
samples in one queue and never block (peer/inbox.py); the loop takes what waits in one batch,
*control* items (own frames, liveliness changes, clash replies) before *data* (the other
robots' seen, embeddings, votes), so a flood on the data keys cannot delay a frame or a
membership change. A sample of another robot meets the injected loss and the key-only checks
in the callback (peer/prefilter.py), and beyond MAX_DATA_QUEUE waiting it is shed there and
counted (``overload``). Own frames that waited together are handed over as one batch, so that
after a stall the robot resumes at the newest (peer/freshness.py).

``info`` queries are answered right in Zenoh's callback thread from a JSON snapshot that the
loop refreshes (at most SNAPSHOT_MAX_AGE_S old): an answer costs the loop nothing and does
not wait behind the data queue. Liveliness is Zenoh's own business (its threads keep our
token alive), so both stay responsive however busy the loop is.

Stopping (SIGINT / SIGTERM set ``stop``) ends the loop within one wait slice; then the
liveliness token is undeclared and the session closed, so the other robots see this one
leave at once rather than after a lease.
"""

from __future__ import annotations

import contextlib
import gc
import json
import logging
import threading
import time
from typing import Any

from codec import (
    DecisionMsg,
    alive_key,
    alive_sub,
    embedding_sub,
    encode,
    frame_key,
    info_key,
    key_of,
    seen_sub,
    vote_sub,
)
from peer import guard as G
from peer.delay_line import DelayLine
from peer.engine import Engine
from peer.identity import ClashWatch, ask_info, parse_info_reply
from peer.inbox import DATA, Inbox
from peer.info import build_info
from peer.linkwatch import LinkWatch
from peer.stop_request import StopRequest

log = logging.getLogger("peer.node")

# Longest single wait of the loop: bounds how late a stop request is noticed.
WAIT_SLICE_S = 0.05
# Longest a log line waits for the loop to go idle.
LOG_DELAY_MAX_S = 0.25
# Samples of the other robots waiting for the loop at most (about 1 s of a 4000/s flood;
# a working fleet of 16 robots sends well under 1000 a second).
MAX_DATA_QUEUE = 4000
# The info snapshot is rebuilt when the loop is idle and this old, or at the latest when
# SNAPSHOT_MAX_AGE_S old.
SNAPSHOT_IDLE_AGE_S = 0.1
SNAPSHOT_MAX_AGE_S = 0.5
# Zenoh's own close gives up on its tasks after 10 s; a supervisor kills us after 5 s
# (peer.launch.Child.stop). Our token is undeclared by then, so the others already saw us
# leave: waiting longer for the teardown of the links buys nothing.
CLOSE_WITHIN_S = 2.5
# A stop slower than this is logged with its times.
SLOW_STOP_S = 1.0


class PeerNode:
    def __init__(self, engine: Engine, zconf: Any, session: Any = None) -> None:
        self.engine = engine
        self.zconf = zconf
        self.session = session  # already open (swarm peer opens it to probe its id), or None
        self.cfg = engine.cfg
        self.inbox = Inbox(MAX_DATA_QUEUE)
        self.zid: str | None = None
        self._pubs: dict[str, Any] = {}
        self.queries = 0
        self.iterations = 0
        self.overload = 0  # data samples shed in the callback (queue full)
        self.muted = 0  # messages not published while yielding to an older clone
        self.started_unix = time.time()
        self.clash: ClashWatch | None = None
        self._snapshot = "{}"
        self._snapshot_t = 0.0
        # ROS 2 in and out (peer/ros2_link.py), when cfg.ros2 is set.
        self.ros2: Any = None
        # --delay-ms: the other robots' samples wait here first (an emulated slow link).
        self.delay = DelayLine(self.cfg.delay_ms / 1000.0, MAX_DATA_QUEUE) \
            if self.cfg.delay_ms > 0 else None
        self.delay_shed = 0  # shed because the delay line was full (the loop's own count)

    # -- Zenoh callbacks: enqueue (or answer from the snapshot), never block -----------------
    def _on_live(self, sample: Any) -> None:
        import zenoh

        self.inbox.put(("live", str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

    def _on_frame(self, sample: Any) -> None:
        source = None
        info = sample.source_info
        if info is not None:
            with contextlib.suppress(Exception):
                source = str(info.source_id.zid)
        self.inbox.put(("frame", sample.payload.to_bytes(), source))

    def _on_data(self, sample: Any) -> None:
        key = str(sample.key_expr)
        if not self.engine.keyfilter.admit(key, self.engine.drops):
            return  # lost or shed, and counted, before it is even copied
        if not self.inbox.put_data((DATA, key, sample.payload.to_bytes())):
            self.overload += 1  # only Zenoh's threads write it; the loop reads it

    def _on_query(self, query: Any) -> None:
        self.queries += 1
        try:
            query.reply(info_key(self.cfg.fleet, self.cfg.robot), self._snapshot,
                        encoding="application/json")
        except Exception:
            log.exception("%s: answering an info query failed", self.cfg.robot)
        finally:
            _quiet(query.drop)

    def _on_clash_reply(self, reply: Any) -> None:
        data = parse_info_reply(reply)
        if data is not None:
            self.inbox.put(("clash", data, None))

    # -- the loop ----------------------------------------------------------------------------
    def run(self, stop: threading.Event, ready: threading.Event | None = None) -> int:
        import sys

        import zenoh

        # Zenoh's callback threads and this loop share the GIL: hand it over within 0.5 ms
        # rather than Python's default 5 ms, or a sample can sit that long before we see it.
        sys.setswitchinterval(0.0005)

        cfg, eng = self.cfg, self.engine
        if isinstance(stop, StopRequest):  # the loop blocks in the inbox: the stop wakes it
            stop.wake_with(self.inbox.wake)
        session = self.session if self.session is not None else zenoh.open(self.zconf)
        # A peer whose TLS handshakes all fail says so within 5 s (peer/linkwatch.py).
        links = LinkWatch.for_config(session, self.zconf, cfg.robot).start()
        entities: list[Any] = []
        token = None
        try:
            self.zid = str(session.info.zid())
            self.clash = ClashWatch(cfg.robot, self.zid, self.started_unix)
            eng.keyfilter.on_spoof = self.clash.soon
            self._refresh_snapshot()
            remote = zenoh.Locality.REMOTE
            liv = session.liveliness()
            entities.append(liv.declare_subscriber(alive_sub(cfg.fleet), self._on_live,
                                                   history=True))
            if cfg.ros2 is None:
                entities.append(session.declare_subscriber(frame_key(cfg.fleet, cfg.robot),
                                                           self._on_frame))
            else:
                from peer.ros2_link import Ros2Link

                self.ros2 = Ros2Link(session, eng, cfg.ros2, self.inbox.put)
            for sub_key in (seen_sub(cfg.fleet), embedding_sub(cfg.fleet), vote_sub(cfg.fleet)):
                entities.append(session.declare_subscriber(sub_key, self._on_data,
                                                           allowed_origin=remote))
            entities.append(session.declare_queryable(info_key(cfg.fleet, cfg.robot),
                                                      self._on_query))
            # `seen` goes out the moment a frame arrives, before the GCN (peer/gather.py).
            eng.publish_now = lambda: self._publish(session)
            # The token last: "alive" means ready to take frames, embeddings and votes.
            token = liv.declare_token(alive_key(cfg.fleet, cfg.robot))
            eng.events.started({"fleet": cfg.fleet, "zid": self.zid, "drop": cfg.drop,
                                "delay_ms": cfg.delay_ms, "seed": cfg.seed,
                                "models": _safe_versions(eng)})
            if eng.events.failed is not None:
                return self._output_failed()
            if ready is not None:
                ready.set()
            # Everything loaded so far lives as long as the process: keep the collector off it.
            gc.collect()
            gc.freeze()
            eng.events.defer = True
            self._loop(session, stop)
            return 0 if eng.events.failed is None else self._output_failed()
        finally:
            t_stop = time.monotonic()
            links.stop()
            eng.events.defer = False
            eng.events.flush()
            try:
                eng.events.summary({**self._counters(), "loop_iterations": self.iterations},
                                   final=True)
            except Exception:  # pragma: no cover - never block shutdown on reporting
                log.exception("final summary failed")
            # Leaving: the token first, so that the others stop waiting for us at once.
            if token is not None:
                _quiet(token.undeclare)
            for ent in reversed(entities):
                _quiet(ent.undeclare)
            if self.ros2 is not None:
                _quiet(self.ros2.close)
            for pub in self._pubs.values():
                _quiet(pub.undeclare)
            t_close = time.monotonic()
            closed = close_within(session, CLOSE_WITHIN_S)
            took = time.monotonic() - t_stop
            if not closed:
                log.warning("%s: Zenoh's session close still running after %g s; exiting "
                            "without waiting for it (the others saw the token go %.2f s ago)",
                            cfg.robot, CLOSE_WITHIN_S, time.monotonic() - t_close)
            elif took > SLOW_STOP_S:
                log.info("%s: stopping took %.2f s (session close %.2f s)", cfg.robot, took,
                         time.monotonic() - t_close)

    def _loop(self, session: Any, stop: threading.Event) -> None:
        eng = self.engine
        every = self.cfg.summary_every_s
        next_summary = time.monotonic() + every if every > 0 else None
        while not stop.is_set() and eng.events.failed is None:
            self.iterations += 1
            dl = eng.next_deadline()
            now = time.monotonic()
            timeout = WAIT_SLICE_S if dl is None else min(WAIT_SLICE_S, max(0.0, dl - now))
            due = self.delay.next_due() if self.delay is not None else None
            if due is not None:
                timeout = min(timeout, max(0.0, due - now))
            control, data = self.inbox.take(timeout)
            if self.delay is not None:
                t = time.monotonic()
                self.delay_shed += self.delay.push(data, t)
                data = self.delay.pop_due(t)
            if control or data:
                self._handle(control, data)  # advances whatever those messages complete
            if dl is not None and time.monotonic() >= dl:
                eng.poll()  # a deadline passed: advance the rounds waiting on it
            self._publish(session)
            # Log when the burst of a frame is over (the wait timed out with no round
            # gathering), or after LOG_DELAY_MAX_S at the latest: writing, and the demo
            # reading and parsing the lines, would otherwise take the CPU from the robots
            # still working on the frame.
            idle = not (control or data) and (dl is None or eng.next_deadline() is None)
            if idle or eng.events.pending_s() > LOG_DELAY_MAX_S:
                eng.events.flush()
            age = time.monotonic() - self._snapshot_t
            if age > SNAPSHOT_MAX_AGE_S or (idle and age > SNAPSHOT_IDLE_AGE_S):
                self._refresh_snapshot()
            if self.clash is not None and self.clash.tick():
                self._ask_clash(session)
            if next_summary is not None and time.monotonic() >= next_summary:
                eng.events.summary(self._counters(), final=False)
                next_summary = time.monotonic() + every

    def _output_failed(self) -> int:
        log.error("%s: stdout: cannot write the event stream: %s; stopping", self.cfg.robot,
                  self.engine.events.failed)
        return 2

    def _handle(self, control: list[tuple[Any, ...]], data: list[tuple[Any, ...]]) -> None:
        """One batch from the inbox: control items in order (own frames that waited together
        as one batch, after the others), then the other robots' samples."""
        frames: list[tuple[bytes, str | None]] = []
        for kind, a, b in control:
            if kind == "frame":
                frames.append((a, b))
            elif kind == "ros2" and self.ros2 is not None:
                self.ros2.on_sample(a, b)
            elif kind == "live":
                self.engine.on_liveliness(a, b)
            elif kind == "clash" and self.clash is not None:
                was = self.clash.conflict
                self.clash.on_info(a)
                if self.clash.conflict is not None and was is None:
                    self.engine.events.clash(self.clash.as_dict() or {})
                    self._refresh_snapshot()
        if frames:
            self.engine.on_own_frames(frames)
        # One at a time, each advancing the rounds: a round that a sample completes votes
        # (or decides) before the rest of the batch is decoded. Measured with 16 robots at
        # 10 Hz, advancing once per batch made the median frame-to-decision latency worse.
        for _, key, payload in data:
            self.engine.on_sample(key, payload, checked=True)

    def _ask_clash(self, session: Any) -> None:
        try:
            ask_info(session, self.cfg.fleet, self.cfg.robot, self._on_clash_reply)
        except Exception:
            log.debug("%s: clash check failed", self.cfg.robot, exc_info=True)

    def _counters(self) -> dict[str, Any]:
        if self.overload or self.delay_shed:
            self.engine.guard.by_reason[G.OVERLOAD] = self.overload + self.delay_shed
        out = self.engine.counters()
        if self.muted:
            out["muted"] = self.muted
        if self.ros2 is not None:
            out["ros2"] = self.ros2.stats()
        return out

    def _refresh_snapshot(self) -> None:
        try:
            info = build_info(self.engine, self.zid, self.queries, counters=self._counters())
            info["started_unix"] = round(self.started_unix, 6)
            info["conflict"] = self.clash.as_dict() if self.clash is not None else None
            self._snapshot = json.dumps(info)
        except Exception:
            log.exception("%s: building the info snapshot failed", self.cfg.robot)
        self._snapshot_t = time.monotonic()

    def _publish(self, session: Any) -> None:
        msgs = self.engine.drain()
        if msgs and self.clash is not None and self.clash.muted:
            self.muted += len(msgs)  # an older process holds our id: it speaks for it
            return
        for msg in msgs:
            key = key_of(msg, self.cfg.fleet)
            pub = self._pubs.get(key)
            if pub is None:
                pub = session.declare_publisher(key, express=True)
                self._pubs[key] = pub
            try:
                pub.put(encode(msg))
            except Exception:
                log.exception("%s: publishing on %s failed", self.cfg.robot, key)
            if self.ros2 is not None and isinstance(msg, DecisionMsg):
                self.ros2.on_decision(msg)


def _safe_versions(eng: Engine) -> dict[str, Any]:
    try:
        return eng.perception.versions()
    except Exception:
        return {}


def close_within(session: Any, within_s: float) -> bool:
    """Close the Zenoh session on a daemon thread and wait at most ``within_s``; True when it
    finished in time. The call releases the GIL, so the process can exit while it runs."""
    t = threading.Thread(target=_quiet, args=(session.close,), name="zenoh-close", daemon=True)
    t.start()
    t.join(within_s)
    return not t.is_alive()


def _quiet(fn: Any) -> None:
    with contextlib.suppress(Exception):
        fn()
