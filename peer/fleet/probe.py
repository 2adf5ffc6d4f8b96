"""Outsiders and an impersonating member against a running secure swarm (issue #15, must show).

Each probe opens a real Zenoh session on loopback, subscribes to the whole fleet, queries
every ``info`` and puts marked payloads; it reports what got in and (through the watcher)
what got out. Used by the intruder test and by ``python -m peer.fleet.probe`` against a
``swarm demo --secure``.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

MARK = b"intruder:"


@dataclass
class ProbeResult:
    name: str
    samples_in: int = 0  # samples of the fleet this session received
    info_replies: int = 0
    puts: dict[str, int] = field(default_factory=dict)  # key -> puts sent
    seen_by_watcher: dict[str, int] = field(default_factory=dict)  # key -> of those, arrived


class Counted:
    """A subscriber callback that counts samples by key (marked ones apart)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.all: Counter = Counter()
        self.marked: Counter = Counter()
        self.event = threading.Event()

    def __call__(self, sample: Any) -> None:
        key = str(sample.key_expr)
        marked = sample.payload.to_bytes().startswith(MARK)
        with self.lock:
            self.all[key] += 1
            if marked:
                self.marked[key] += 1
        self.event.set()

    def total(self) -> int:
        with self.lock:
            return sum(self.all.values())

    def count(self, part: str) -> int:
        """Samples whose key contains ``part``, e.g. ``/embedding/``."""
        with self.lock:
            return sum(n for k, n in self.all.items() if part in k)

    def marked_on(self, key: str) -> int:
        with self.lock:
            return self.marked[key]


def _config(conf_json: dict[str, Any] | None, member_dir: Path | None, listen: str,
            connect: str) -> Any:
    import zenoh

    if member_dir is not None:
        from peer.fleet.runtime import session_config

        return session_config(member_dir, [listen], [connect])
    conf = zenoh.Config.from_json5(json.dumps(conf_json or {}))
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", json.dumps([listen]))
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    return conf


def no_client_cert_config(ca: Path) -> dict[str, Any]:
    """TLS that trusts the fleet CA but shows no certificate of its own."""
    return {"transport": {"link": {"tls": {"root_ca_certificate": str(ca)}}}}


def run_probe(name: str, conf: Any, fleet: str, watcher: Counted | None,
              puts: dict[str, int], settle_s: float = 1.0, info_timeout_s: float = 2.0,
              wait_link_s: float = 0.0) -> ProbeResult:
    """Open a session, count what comes in, query info, put ``puts`` (key -> count)."""
    import zenoh

    res = ProbeResult(name)
    got = Counted()
    with zenoh.open(conf) as s:
        sub = s.declare_subscriber(f"swarm/{fleet}/**", got)
        if wait_link_s > 0:  # a member: wait until its samples flow (bounded)
            got.event.wait(wait_link_s)
        else:
            time.sleep(settle_s)  # an outsider: nothing can come; give it the chance anyway
        res.info_replies = sum(1 for r in s.get(f"swarm/{fleet}/robot/*/info",
                                                timeout=info_timeout_s) if r.ok is not None)
        for key, n in puts.items():
            pub = s.declare_publisher(key)
            for i in range(n):
                pub.put(MARK + str(i).encode())
            pub.undeclare()
        res.puts = dict(puts)
        time.sleep(settle_s)  # marked puts in flight reach the watcher
        sub.undeclare()
        res.samples_in = got.total()
    if watcher is not None:
        res.seen_by_watcher = {k: watcher.marked_on(k) for k in puts}
    return res


def main(argv: list[str] | None = None) -> int:
    """Probe a running ``swarm demo --secure DIR --port P`` (see docs/security.md)."""
    import zenoh

    from peer.fleet.runtime import session_config

    p = argparse.ArgumentParser(prog="python -m peer.fleet.probe")
    p.add_argument("dir", type=Path, help="the demo's fleet folder")
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--other-fleet", type=Path, required=True,
                   help="a fleet folder of another CA (swarm fleet init OTHER --robots r2)")
    p.add_argument("--fleet", default="default")
    p.add_argument("--n", type=int, default=200)
    a = p.parse_args(argv)
    hub, tls_any, f = f"tls/127.0.0.1:{a.port}", "tls/127.0.0.1:0", a.fleet
    from peer.info import fetch_infos

    watcher = Counted()
    out: dict[str, Any] = {}
    with zenoh.open(session_config(a.dir / "watch", [tls_any], [hub])) as w:
        w.declare_subscriber(f"swarm/{f}/**", watcher)
        watcher.event.wait(10)
        time.sleep(1.0)
        before = fetch_infos(w, f, timeout=2.0)
        out["watch"] = {"info_replies": sorted(before),
                        "embeddings_received": watcher.count("/embedding/"),
                        "embedding_senders": sorted({k.split("/")[3] for k in watcher.all
                                                     if "/embedding/" in k})}
        probes = [
            ("member r3", None, a.dir / "r3", tls_any,
             {f"swarm/{f}/robot/r3/probe": a.n, f"swarm/{f}/robot/r2/vote/1": a.n}),
            ("plain tcp", {}, None, "tcp/127.0.0.1:0",
             {f"swarm/{f}/robot/r2/vote/1": a.n}),
            ("other CA", None, a.other_fleet / "r2", tls_any,
             {f"swarm/{f}/robot/r2/vote/1": a.n}),
            ("no client cert", no_client_cert_config(a.dir / "ca.pem"), None, tls_any,
             {f"swarm/{f}/robot/r2/vote/1": a.n}),
        ]
        for name, cj, md, listen, puts in probes:
            conf = _config(cj, md, listen, hub.replace("tls/", "tcp/") if name == "plain tcp"
                           else hub)
            r = run_probe(name, conf, f, watcher, puts,
                          wait_link_s=10.0 if md is not None and name.startswith("member")
                          else 0.0)
            out[name] = asdict(r)
        after = fetch_infos(w, f, timeout=2.0)
    out["rejected_before"] = {r: i.get("rejected_by_reason") for r, i in before.items()}
    out["rejected_after"] = {r: i.get("rejected_by_reason") for r, i in after.items()}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
