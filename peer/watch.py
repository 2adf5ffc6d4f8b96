"""A live view of a fleet from any machine that reaches it over Zenoh (``swarm watch``).

Subscribes to ``swarm/<fleet>/robot/**`` (embeddings, votes, decisions) and to the liveliness
tokens, and queries every robot's ``info`` once per refresh. Callbacks only enqueue; decoding,
counting and the info queries happen on the refresh loop.
"""

from __future__ import annotations

import queue
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from codec import CodecError, decode_sample, parse_key
from swarm.classes import ACTIONS


@dataclass
class RobotView:
    robot: str
    alive: bool = False
    votes: dict[int, Any] = field(default_factory=dict)  # human -> last VoteMsg
    decisions: dict[int, Any] = field(default_factory=dict)  # human -> last DecisionMsg
    counts: Counter = field(default_factory=Counter)  # kind -> messages this interval
    rates: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)


class FleetView:
    def __init__(self, fleet: str = "default") -> None:
        self.fleet = fleet
        self.robots: dict[str, RobotView] = {}
        self.invalid = 0
        self.q: queue.SimpleQueue = queue.SimpleQueue()
        self._t_rates = time.monotonic()

    # callbacks (Zenoh threads): enqueue only
    def on_sample(self, sample: Any) -> None:
        self.q.put(("data", str(sample.key_expr), sample.payload.to_bytes()))

    def on_live(self, sample: Any) -> None:
        import zenoh

        self.q.put(("live", str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

    def _robot(self, r: str) -> RobotView:
        if r not in self.robots:
            self.robots[r] = RobotView(r)
        return self.robots[r]

    def drain(self) -> None:
        while True:
            try:
                kind, key, val = self.q.get_nowait()
            except queue.Empty:
                break
            self.take(kind, key, val)

    def take(self, kind: str, key: str, val: Any) -> None:
        try:
            parsed = parse_key(key)
        except CodecError:
            self.invalid += 1
            return
        if kind == "live":
            self._robot(parsed.robot).alive = bool(val)
            return
        if parsed.kind not in ("embedding", "vote", "decision"):
            return
        rv = self._robot(parsed.robot)
        rv.counts[parsed.kind] += 1
        if parsed.kind == "embedding":
            return  # counted; the content is for the robots
        try:
            msg = decode_sample(key, val)
        except CodecError:
            self.invalid += 1
            return
        table = rv.votes if parsed.kind == "vote" else rv.decisions
        table[msg.human] = msg

    def roll_rates(self) -> None:
        now = time.monotonic()
        dt = max(1e-3, now - self._t_rates)
        self._t_rates = now
        for rv in self.robots.values():
            rv.rates = {k: rv.counts.get(k, 0) / dt for k in ("embedding", "vote", "decision")}
            rv.counts.clear()

    def set_infos(self, infos: dict[str, dict[str, Any]]) -> None:
        for r, info in infos.items():
            rv = self._robot(r)
            rv.info = info

    def render(self) -> str:
        humans = sorted({h for rv in self.robots.values()
                         for h in list(rv.votes) + list(rv.decisions)})
        lines = [f"fleet {self.fleet}  robots alive: "
                 f"{', '.join(r for r, rv in sorted(self.robots.items()) if rv.alive) or '-'}"
                 f"  ({time.strftime('%H:%M:%S')})", ""]
        head = f"{'robot':<6} {'alive':<5} {'frames':>6} {'emb/s':>6} {'vote/s':>6} " \
               f"{'dec/s':>6} {'dropped':>8} {'rejected':>8} {'p50ms':>6}  peers"
        lines.append(head)
        for r, rv in sorted(self.robots.items()):
            i = rv.info
            lat = (i.get("latency_ms") or {}).get("p50")
            lines.append(
                f"{r:<6} {'yes' if rv.alive else 'no':<5} {i.get('frames', '-')!s:>6} "
                f"{rv.rates.get('embedding', 0):6.1f} {rv.rates.get('vote', 0):6.1f} "
                f"{rv.rates.get('decision', 0):6.1f} {i.get('dropped', '-')!s:>8} "
                f"{i.get('rejected', '-')!s:>8} {'-' if lat is None else f'{lat:.1f}':>6}  "
                f"{','.join(i.get('alive_peers', [])) or '-'}")
        for h in humans:
            lines += ["", f"human {h}:",
                      f"  {'robot':<6} {'mode':<14} {'vote':<14} {'conf':>5}  "
                      f"{'consensus':<14} {'n':>2} {'frame':>6}"]
            for r, rv in sorted(self.robots.items()):
                v, d = rv.votes.get(h), rv.decisions.get(h)
                mode = (rv.info.get("modes") or {}).get(str(h)) or (v.mode if v else "-")
                lines.append(
                    f"  {r:<6} {mode:<14} {_action(v.pred) if v else '-':<14} "
                    f"{f'{v.conf:.2f}' if v else '-':>5}  "
                    f"{_action(d.pred) if d else '-':<14} {d.n if d else '-'!s:>2} "
                    f"{d.frame if d else '-'!s:>6}")
        rej: Counter = Counter()
        drop: Counter = Counter()
        for rv in self.robots.values():
            rej.update(rv.info.get("rejected_by_reason") or {})
            drop.update(rv.info.get("dropped_by_kind") or {})
        lines += ["", f"rejected by reason: {dict(rej) or '-'}",
                  f"dropped by kind: {dict(drop) or '-'}",
                  f"undecodable here: {self.invalid}"]
        return "\n".join(lines)


def _action(a: int) -> str:
    return f"{a}:{ACTIONS[a]}" if 0 <= a < len(ACTIONS) else str(a)


def collect_infos(session: Any, fleet: str, timeout: float) -> dict[str, dict[str, Any]]:
    from peer.info import fetch_infos

    try:
        return fetch_infos(session, fleet, timeout=timeout)
    except Exception:
        return {}


def run_watch(session: Any, fleet: str, interval: float, once: bool, stream: Any,
              stop: Any) -> int:
    from codec import alive_sub

    view = FleetView(fleet)
    subs = [session.declare_subscriber(f"swarm/{fleet}/robot/**", view.on_sample),
            session.liveliness().declare_subscriber(alive_sub(fleet), view.on_live,
                                                    history=True)]
    tty = hasattr(stream, "isatty") and stream.isatty()
    try:
        while not stop.is_set():
            stop.wait(interval)
            view.drain()
            view.set_infos(collect_infos(session, fleet, min(1.0, interval)))
            view.drain()
            view.roll_rates()
            text = view.render()
            if tty and not once:
                stream.write("\x1b[H\x1b[2J" + text + "\n")
            else:
                stream.write(text + "\n\n")
            stream.flush()
            if once:
                break
    finally:
        for s in subs:
            s.undeclare()
    return 0

