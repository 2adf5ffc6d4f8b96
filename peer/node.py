"""The robot peer process: one Zenoh session, one loop thread, the engine in between.

Zenoh delivers samples, liveliness changes and queries on its own threads; our callbacks only
put them on a queue (they never block and never call Zenoh). The loop thread takes them off
one at a time, waiting no longer than the engine's next deadline, feeds the engine, publishes
what it produced and answers ``info`` queries. Stopping (SIGINT / SIGTERM set ``stop``) ends
the loop within one wait slice; then the liveliness token is undeclared and the session
closed, so the other robots see this one leave at once rather than after a lease.
"""

from __future__ import annotations

import contextlib
import gc
import json
import logging
import queue
import threading
import time
from typing import Any

from codec import (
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
from peer.engine import Engine
from peer.info import build_info
from peer.linkwatch import LinkWatch

log = logging.getLogger("peer.node")

# Longest single wait of the loop: bounds how late a stop request is noticed.
WAIT_SLICE_S = 0.05
# Longest a log line waits for the loop to go idle.
LOG_DELAY_MAX_S = 0.25


class PeerNode:
    def __init__(self, engine: Engine, zconf: Any) -> None:
        self.engine = engine
        self.zconf = zconf
        self.cfg = engine.cfg
        self.q: queue.SimpleQueue = queue.SimpleQueue()
        self.zid: str | None = None
        self._pubs: dict[str, Any] = {}
        self.queries = 0
        self.iterations = 0

    # -- Zenoh callbacks: enqueue only -------------------------------------------------------
    def _on_live(self, sample: Any) -> None:
        import zenoh

        self.q.put(("live", str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

    def _on_data(self, sample: Any) -> None:
        self.q.put(("data", str(sample.key_expr), sample.payload.to_bytes()))

    def _on_query(self, query: Any) -> None:
        self.q.put(("query", query, None))

    # -- the loop ----------------------------------------------------------------------------
    def run(self, stop: threading.Event, ready: threading.Event | None = None) -> int:
        import sys

        import zenoh

        # Zenoh's callback threads and this loop share the GIL: hand it over within 0.5 ms
        # rather than Python's default 5 ms, or a sample can sit that long before we see it.
        sys.setswitchinterval(0.0005)

        cfg, eng = self.cfg, self.engine
        session = zenoh.open(self.zconf)
        # A peer whose TLS handshakes all fail says so within 5 s (peer/linkwatch.py).
        links = LinkWatch.for_config(session, self.zconf, cfg.robot).start()
        entities: list[Any] = []
        token = None
        try:
            self.zid = str(session.info.zid())
            remote = zenoh.Locality.REMOTE
            liv = session.liveliness()
            entities.append(liv.declare_subscriber(alive_sub(cfg.fleet), self._on_live,
                                                   history=True))
            entities.append(session.declare_subscriber(frame_key(cfg.fleet, cfg.robot),
                                                       self._on_data))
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
                                "seed": cfg.seed, "models": _safe_versions(eng)})
            if ready is not None:
                ready.set()
            # Everything loaded so far lives as long as the process: keep the collector off it.
            gc.collect()
            gc.freeze()
            eng.events.defer = True
            self._loop(session, stop)
            return 0
        finally:
            links.stop()
            eng.events.defer = False
            eng.events.flush()
            try:
                eng.events.summary({**eng.counters(), "loop_iterations": self.iterations},
                                   final=True)
            except Exception:  # pragma: no cover - never block shutdown on reporting
                log.exception("final summary failed")
            # Leaving: the token first, so that the others stop waiting for us at once.
            if token is not None:
                _quiet(token.undeclare)
            for ent in reversed(entities):
                _quiet(ent.undeclare)
            for pub in self._pubs.values():
                _quiet(pub.undeclare)
            _quiet(session.close)

    def _loop(self, session: Any, stop: threading.Event) -> None:
        eng = self.engine
        every = self.cfg.summary_every_s
        next_summary = time.monotonic() + every if every > 0 else None
        while not stop.is_set():
            self.iterations += 1
            dl = eng.next_deadline()
            now = time.monotonic()
            timeout = WAIT_SLICE_S if dl is None else min(WAIT_SLICE_S, max(0.0, dl - now))
            try:
                ev = self.q.get(timeout=timeout) if timeout > 0 else self.q.get_nowait()
            except queue.Empty:
                ev = None
            if ev is not None:
                self._handle(session, ev)  # advances whatever that message completes
            if dl is not None and time.monotonic() >= dl:
                eng.poll()  # a deadline passed: advance the rounds waiting on it
            self._publish(session)
            # Log when the burst of a frame is over (the wait timed out with no round
            # gathering), or after LOG_DELAY_MAX_S at the latest: writing, and the demo
            # reading and parsing the lines, would otherwise take the CPU from the robots
            # still working on the frame.
            idle = ev is None and (dl is None or eng.next_deadline() is None)
            if idle or eng.events.pending_s() > LOG_DELAY_MAX_S:
                eng.events.flush()
            if next_summary is not None and time.monotonic() >= next_summary:
                eng.events.summary(eng.counters(), final=False)
                next_summary = time.monotonic() + every

    def _handle(self, session: Any, ev: tuple[str, Any, Any]) -> None:
        kind, a, b = ev
        if kind == "data":
            self.engine.on_sample(a, b)
        elif kind == "live":
            self.engine.on_liveliness(a, b)
        elif kind == "query":
            self._answer(a)

    def _answer(self, query: Any) -> None:
        self.queries += 1
        try:
            info = build_info(self.engine, self.zid, self.queries)
            query.reply(info_key(self.cfg.fleet, self.cfg.robot), json.dumps(info),
                        encoding="application/json")
        except Exception:
            log.exception("%s: answering an info query failed", self.cfg.robot)
        finally:
            _quiet(query.drop)

    def _publish(self, session: Any) -> None:
        for msg in self.engine.drain():
            key = key_of(msg, self.cfg.fleet)
            pub = self._pubs.get(key)
            if pub is None:
                pub = session.declare_publisher(key, express=True)
                self._pubs[key] = pub
            try:
                pub.put(encode(msg))
            except Exception:
                log.exception("%s: publishing on %s failed", self.cfg.robot, key)


def _safe_versions(eng: Engine) -> dict[str, Any]:
    try:
        return eng.perception.versions()
    except Exception:
        return {}


def _quiet(fn: Any) -> None:
    with contextlib.suppress(Exception):
        fn()
