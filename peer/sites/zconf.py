"""The Zenoh configs of the sites: robots, site routers and the sim, plain or secure.

Robots (mode peer): multicast scouting on their site LAN only (``lan0``), so that the robots
of a site mesh directly, and an explicit link to their site router. Gossip is off: the
robots of a site already hear each other's scouts, and a router's gossip would tell them of
addresses in the other sites (the other routers' backbone addresses, the far robots) that
they cannot reach from their LAN: they would keep dialling those for nothing.

Site routers (mode router): no scouting at all; they listen on every interface of their
namespace (site LAN, backbone, sim link) and dial the other routers' backbone addresses,
retrying quickly, so that a healed backbone is used again within a second or so.

With ``--secure`` the same shapes come from the fleet's own generators
(:func:`peer.fleet.zconfig.member_config` and :func:`peer.fleet.policy.access_control`),
written as member folders that ``--secure`` accepts. A receiver behind a router sees the
router's certificate, not the sender's, so a site router is the gate for its robots: its
access control names only its own site's robots (each may put only under its own keys), the
sim, the watcher and the other routers (relays). Robots keep the whole fleet's block.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from peer.fleet.policy import access_control, members_of
from peer.fleet.store import CA_CERT, CERT, KEY, ZCONF, load_spec
from peer.fleet.zconfig import TlsFiles, member_config, write_config
from peer.sites.topology import Sites

LEASE = {"lease": 1000, "keep_alive": 4,
         # A link that cannot take a blocking message (declarations, liveliness) for 250 ms
         # is closed: Zenoh's 5 s default freezes a router's routing while a cut backbone
         # link holds it (measured: the whole site stood still for 10 s).
         "queue": {"congestion_control": {"block": {"wait_before_close": 250_000}}}}
# Routers redial a lost router every 250 ms at first, at most every 500 ms.
RETRY = {"period_init_ms": 250, "period_max_ms": 500, "period_increase_factor": 1.5}
ROBOT_IFACE = "lan0"


def _scouting(multicast: bool) -> dict[str, Any]:
    return {"multicast": {"enabled": multicast, "address": "224.0.0.224:7446",
                          "interface": ROBOT_IFACE,
                          # Peers dial the peers they scout; the router is dialled explicitly.
                          "autoconnect": {"peer": ["peer"], "router": []}, "listen": True},
            "gossip": {"enabled": False}}


def robot_shape(t: Sites, robot: str, scheme: str) -> dict[str, Any]:
    k = t.site_of(robot)
    return {"mode": "peer", "listen": {"endpoints": [f"{scheme}/0.0.0.0:0"]},
            "connect": {"endpoints": [t.endpoint(t.router_lan_ip(k), scheme)], "retry": RETRY},
            "scouting": _scouting(True)}


def router_shape(t: Sites, k: int, scheme: str) -> dict[str, Any]:
    others = [t.endpoint(t.router_bb_ip(j), scheme) for j in t.site_ids if j != k]
    return {"mode": "router",
            "listen": {"endpoints": [f"{scheme}/0.0.0.0:{t.port}"]},
            "connect": {"endpoints": others, "retry": RETRY},
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}}}


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(
            out.get(key), dict) else value
    return out


def plain_configs(t: Sites, out: Path) -> dict[str, Path]:
    """One JSON5 file per robot and router under ``out``: {member id: path}."""
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    for r in t.robots:
        conf = _merge(robot_shape(t, r, "tcp"), {"transport": {"link": {"tx": LEASE}}})
        paths[r] = out / f"{r}.json5"
        write_config(paths[r], conf, f"robot {r} of site {t.site_of(r)} (peer/sites/zconf.py)")
    for k in t.site_ids:
        conf = _merge(router_shape(t, k, "tcp"), {"transport": {"link": {"tx": LEASE}}})
        paths[t.router(k)] = out / f"{t.router(k)}.json5"
        write_config(paths[t.router(k)], conf, f"site router {t.router(k)} (peer/sites/zconf.py)")
    return paths


def secure_configs(t: Sites, fleet_dir: Path, out: Path) -> dict[str, Path]:
    """Member folders under ``out`` (robots, routers, sim, watch) for ``--secure``: each a
    zenoh.json5 naming the fleet's certificate files. {member id: folder}."""
    fleet_dir = fleet_dir.resolve()
    spec = load_spec(fleet_dir)
    missing = [m for m in [*t.robots, *t.routers] if m not in {x.id for x in spec.members}]
    if missing:
        raise ValueError(f"{fleet_dir}: the fleet lacks members {', '.join(missing)}")
    fleet_acl = access_control(spec.fleet, members_of(t.robots, t.routers))
    folders: dict[str, Path] = {}

    def files(member: str) -> TlsFiles:
        return TlsFiles(fleet_dir / CA_CERT, fleet_dir / member / CERT, fleet_dir / member / KEY)

    def put(member: str, conf: dict[str, Any], what: str) -> None:
        d = out / member
        d.mkdir(parents=True, exist_ok=True)
        write_config(d / ZCONF, conf, f"{what}, fleet {spec.fleet} (peer/sites/zconf.py)")
        folders[member] = d

    for r in t.robots:
        base = member_config(files(r), fleet_acl)
        put(r, _merge(base, robot_shape(t, r, "tls")), f"robot {r} of site {t.site_of(r)}")
    for k in t.site_ids:
        # The gate of site k: its own robots, sim, watch and the routers, nobody else.
        acl = access_control(spec.fleet, members_of(t.robots_of(k), t.routers))
        base = member_config(files(t.router(k)), acl, mode="router", multicast=False)
        put(t.router(k), _merge(base, router_shape(t, k, "tls")), f"site router {t.router(k)}")
    for m in ("sim", "watch"):
        base = member_config(files(m), fleet_acl, listen=(), multicast=False, mode="client")
        put(m, base, f"{m}, a client of the site routers")
    return folders


def describe(path: Path) -> str:
    """The config as one JSON line (logs, docs)."""
    from peer.fleet.zconfig import read_config

    return json.dumps(read_config(path))
