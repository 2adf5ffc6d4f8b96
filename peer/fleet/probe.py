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
    info_replies: list[str] = field(default_factory=list)  # robots whose info answered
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
    # A TLS listener needs a key: the probe without a certificate only dials.
    conf.insert_json5("listen/endpoints", json.dumps([listen] if listen else []))
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    return conf


def no_client_cert_config(ca: Path) -> dict[str, Any]:
    """TLS that trusts the fleet CA but shows no certificate of its own."""
    return {"transport": {"link": {"tls": {"root_ca_certificate": str(ca)}}}}


def run_probe(name: str, conf: Any, fleet: str, watcher: Counted | None,
              puts: dict[str, int], settle_s: float = 0.5, info_timeout_s: float = 1.0,
              link_to: str | None = None, link_wait_s: float = 10.0) -> ProbeResult:
    """Open a session, count what comes in, query info, put ``puts`` (key -> count).

    ``link_to``: a session id (the watcher's) to wait for a direct link to first (a member's
    probe: gossip meshes it with the watcher; bounded by ``link_wait_s``)."""
    import zenoh

    res = ProbeResult(name)
    got = Counted()
    with zenoh.open(conf) as s:
        # Remote samples only: its own puts looping back are not "getting in".
        sub = s.declare_subscriber(f"swarm/{fleet}/**", got,
                                   allowed_origin=zenoh.Locality.REMOTE)
        if link_to is not None:
            end = time.monotonic() + link_wait_s
            while (link_to not in {str(z) for z in s.info.peers_zid()}
                   and time.monotonic() < end):
                time.sleep(0.05)
        time.sleep(settle_s)  # declarations exchanged; an outsider gets its chance anyway
        res.info_replies = sorted(
            str(r.ok.key_expr).split("/")[3] for r in s.get(f"swarm/{fleet}/robot/*/info",
                                                            timeout=info_timeout_s)
            if r.ok is not None)
        for key, n in puts.items():
            # Blocking: a burst of puts must not be dropped by our own full queue.
            pub = s.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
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


@dataclass(frozen=True)
class Intruder:
    name: str
    conf: Any
    puts: dict[str, int]
    member: bool = False


def intruders(fleet_dir: Path, other_fleet_dir: Path, hub: str, fleet: str, n: int,
              as_member: str = "r3", victim: str = "r2") -> list[Intruder]:
    """The impersonating member and the three outsiders of issue #15."""
    tls_any = "tls/127.0.0.1:0"
    own = f"swarm/{fleet}/robot/{as_member}/probe"
    forged = f"swarm/{fleet}/robot/{victim}/vote/1"
    return [
        Intruder(f"member {as_member}", _config(None, fleet_dir / as_member, tls_any, hub),
                 {own: n, forged: n}, member=True),
        Intruder("plain tcp", _config({}, None, "tcp/127.0.0.1:0",
                                      hub.replace("tls/", "tcp/", 1)), {forged: n}),
        Intruder("other CA", _config(None, other_fleet_dir / victim, tls_any, hub),
                 {forged: n}),
        Intruder("no client cert", _config(no_client_cert_config(fleet_dir / "ca.pem"), None,
                                           "", hub), {forged: n}),
    ]


def main(argv: list[str] | None = None) -> int:
    """Probe a running ``swarm demo --secure DIR --port P`` (see docs/security.md)."""
    import zenoh

    from peer.fleet.runtime import session_config
    from peer.info import fetch_infos

    p = argparse.ArgumentParser(prog="python -m peer.fleet.probe")
    p.add_argument("dir", type=Path, help="the demo's fleet folder")
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--other-fleet", type=Path, required=True,
                   help="a fleet folder of another CA (swarm fleet init OTHER --robots r2)")
    p.add_argument("--fleet", default="default")
    p.add_argument("--n", type=int, default=200)
    a = p.parse_args(argv)
    hub, f = f"tls/127.0.0.1:{a.port}", a.fleet
    watcher = Counted()
    out: dict[str, Any] = {}
    with zenoh.open(session_config(a.dir / "watch", ["tls/127.0.0.1:0"], [hub])) as w:
        w.declare_subscriber(f"swarm/{f}/**", watcher)
        watcher.event.wait(10)
        time.sleep(1.0)
        before = fetch_infos(w, f, timeout=1.5)
        out["watch"] = {"info_replies": sorted(before),
                        "embeddings_received_1s": watcher.count("/embedding/"),
                        "embedding_senders": sorted({k.split("/")[3] for k in watcher.all
                                                     if "/embedding/" in k})}
        wz = str(w.info.zid())
        for it in intruders(a.dir, a.other_fleet, hub, f, a.n):
            r = run_probe(it.name, it.conf, f, watcher, it.puts,
                          link_to=wz if it.member else None)
            out[it.name] = asdict(r)
        after = fetch_infos(w, f, timeout=1.5)
    out["counters_before"] = {r: {k: i.get(k) for k in ("rejected", "rejected_by_reason")}
                              for r, i in sorted(before.items())}
    out["counters_after"] = {r: {k: i.get(k) for k in ("rejected", "rejected_by_reason")}
                             for r, i in sorted(after.items())}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
