"""An enrolled robot of one site publishing as a robot of another site, through the routers.

Behind a router a receiver's access control sees the router's certificate, not the
sender's, so only the sender's own site router can refuse a put made under someone else's
keys. This check runs two real sessions in the namespaces of a secure sites run:

* a *watcher* (the fleet's ``watch`` member) in site 2, a client of site router 2,
  subscribed to ``swarm/<fleet>/robot/*/probe``;
* an *intruder* in site 1 holding robot ``r1``'s real certificate and key, a client of site
  router 1, putting marked samples under its own key ``robot/r1/probe`` (allowed: the path
  works) and under ``robot/<victim>/probe`` of a robot of site 2 (denied by router 1).

``python -m peer.sites.spoof watch|send ...`` is each side; :func:`spoof_check` runs both.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

MARK = b"spoof-probe:"


def _session(member: Path, endpoint: str) -> Any:
    from peer.fleet.runtime import session_config
    from peer.zenoh_args import open_session

    conf = session_config(member, [], [endpoint])
    conf.insert_json5("mode", json.dumps("client"))
    return open_session(conf)


def _emit(event: str, **fields: Any) -> None:
    print(json.dumps({"t": round(time.time(), 3), "event": event, **fields}), flush=True)


def watch(member: Path, endpoint: str, fleet: str, seconds: float) -> None:
    counts: Counter[str] = Counter()
    lock = threading.Lock()

    def on_sample(s: Any) -> None:
        if s.payload.to_bytes().startswith(MARK):
            with lock:
                counts[str(s.key_expr)] += 1

    with _session(member, endpoint) as s:
        sub = s.declare_subscriber(f"swarm/{fleet}/robot/*/probe", on_sample)
        time.sleep(0.5)  # the subscription reaches the routers
        _emit("ready")
        time.sleep(seconds)
        sub.undeclare()
    with lock:
        _emit("result", received=dict(counts))


def send(member: Path, endpoint: str, fleet: str, own: str, victim: str, n: int) -> None:
    with _session(member, endpoint) as s:
        time.sleep(0.5)  # the routers' subscriptions reach this session
        for i in range(n):
            for robot in (own, victim):
                s.put(f"swarm/{fleet}/robot/{robot}/probe", MARK + str(i).encode())
            time.sleep(0.05)
        time.sleep(0.3)
    _emit("result", sent={own: n, victim: n})


def spoof_check(run: Any, n: int = 20) -> dict[str, Any]:
    """Run watcher (site 2) and intruder (site 1, as its first robot) in the namespaces."""
    t = run.t
    if t.sites < 2:
        raise ValueError("the spoof check needs two sites")
    own, victim = t.robots_of(1)[0], t.robots_of(2)[0]
    fleet = "default"

    def child(name: str, ns: str, argv: list[str]) -> Any:
        return run.child(name, ns, ["peer.sites.spoof", *argv])

    w = child("spoof-watch", victim, ["watch", "--member", str(run.members["watch"]),
                                      "--connect", t.endpoint(t.router_lan_ip(2), "tls"),
                                      "--fleet", fleet, "--seconds", str(2.0 + n * 0.05)])
    try:
        if w.wait_event("ready", 60.0) is None:
            raise RuntimeError(f"spoof watcher did not start: {w.stderr_tail(600)}")
        i = child("spoof-send", own, ["send", "--member", str(run.members[own]), "--connect",
                                      t.endpoint(t.router_lan_ip(1), "tls"), "--fleet", fleet,
                                      "--own", own, "--victim", victim, "--n", str(n)])
        sent = i.wait_event("result", 60.0)
        i.stop()
        got = w.wait_event("result", 60.0)
    finally:
        w.stop()
    received = (got or {}).get("received", {})
    key = f"swarm/{fleet}/robot/{{}}/probe"
    return {"as": own, "victim": victim, "sent": (sent or {}).get("sent"),
            "received_own": int(received.get(key.format(own), 0)),
            "received_victim": int(received.get(key.format(victim), 0))}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m peer.sites.spoof")
    p.add_argument("role", choices=("watch", "send"))
    p.add_argument("--member", required=True, type=Path, help="member folder (zenoh.json5)")
    p.add_argument("--connect", required=True, help="the site router, tls/HOST:PORT")
    p.add_argument("--fleet", default="default")
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--own", default="r1")
    p.add_argument("--victim", default="r2")
    p.add_argument("--n", type=int, default=20)
    a = p.parse_args(argv)
    if a.role == "watch":
        watch(a.member, a.connect, a.fleet, a.seconds)
    else:
        send(a.member, a.connect, a.fleet, a.own, a.victim, a.n)
    return 0


if __name__ == "__main__":
    sys.exit(main())
