"""Build and tear down the sites of :mod:`peer.sites.topology` with ``ip netns``/``ip link``.

Every address lives inside namespaces whose names start with the topology's prefix: nothing
is added to the host's interfaces or routes. Teardown deletes every namespace carrying the
prefix (the veths and bridges inside go with them), so a run that died half-way is cleaned
up by the next ``down``.
"""

from __future__ import annotations

import logging
import subprocess

from peer.sites.topology import Sites

log = logging.getLogger(__name__)

# TCP retransmissions before a router's kernel aborts a link that stopped answering: 2 means
# after about 1.4 s (200 ms minimum RTO, doubled each time). Zenoh (1.10) closes a TCP link
# whose lease ran out with a 10 s SO_LINGER, and its router forwards nothing while that close
# waits for unsent data to drain (eclipse-zenoh/zenoh #2718, #1101): with Linux's default of
# 15 the whole site stood still for 10 s after a backbone cut; with 2 the wait ends when the
# kernel gives the connection up, shortly after the 1 s lease.
ROUTER_TCP_RETRIES2 = 2


class NetnsError(RuntimeError):
    """An ``ip`` command failed (not root, no iproute2, a name already taken...)."""


def ip(*args: str) -> None:
    try:
        subprocess.run(["ip", *args], check=True, capture_output=True, text=True, timeout=20)
    except FileNotFoundError as exc:
        raise NetnsError("needs iproute2 (the ip command)") from exc
    except subprocess.CalledProcessError as exc:
        raise NetnsError(f"ip {' '.join(args)}: {exc.stderr.strip() or exc}") from exc


def namespaces(prefix: str) -> list[str]:
    try:
        out = subprocess.run(["ip", "netns", "list"], check=True, capture_output=True,
                             text=True, timeout=20).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise NetnsError(f"ip netns list: {exc}") from exc
    names = [line.split()[0] for line in out.splitlines() if line.strip()]
    return [n for n in names if n.startswith(prefix + "-")]


def _bridge_ns(ns: str) -> None:
    ip("netns", "add", ns)
    ip("-n", ns, "link", "set", "lo", "up")
    ip("-n", ns, "link", "add", "br0", "type", "bridge")
    ip("-n", ns, "link", "set", "br0", "up")


def _host(ns: str) -> None:
    ip("netns", "add", ns)
    ip("-n", ns, "link", "set", "lo", "up")


def _plug(ns: str, dev: str, bridge_ns: str, port: str, addr: str) -> None:
    """A veth from ``ns`` (``dev`` = ``addr``/24) to the bridge in ``bridge_ns``."""
    ip("link", "add", dev, "netns", ns, "type", "veth", "peer", "name", port, "netns",
       bridge_ns)
    ip("-n", bridge_ns, "link", "set", port, "master", "br0", "up")
    ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
    ip("-n", ns, "link", "set", dev, "up")


def up(t: Sites) -> None:
    if namespaces(t.prefix):
        raise NetnsError(f"namespaces {t.prefix}-* exist already: run down first")
    try:
        _bridge_ns(t.ns("bb"))
        _host(t.ns("sim"))
        for k in t.site_ids:
            lan, gw = t.ns(f"lan{k}"), t.ns(t.router(k))
            _bridge_ns(lan)
            _host(gw)
            # A router gives a dead TCP link up within the Zenoh lease (see tcp_retries2).
            ip("netns", "exec", gw, "sysctl", "-q", "-w",
               f"net.ipv4.tcp_retries2={ROUTER_TCP_RETRIES2}")
            _plug(gw, "lan0", lan, "gw", t.router_lan_ip(k))
            _plug(gw, "bb0", t.ns("bb"), f"s{k}", t.router_bb_ip(k))
            # The sim's own link to this router: a point-to-point veth, no bridge.
            ip("link", "add", "sim0", "netns", gw, "type", "veth", "peer", "name", f"site{k}",
               "netns", t.ns("sim"))
            ip("-n", gw, "addr", "add", f"{t.router_sim_ip(k)}/24", "dev", "sim0")
            ip("-n", gw, "link", "set", "sim0", "up")
            ip("-n", t.ns("sim"), "addr", "add", f"{t.sim_ip(k)}/24", "dev", f"site{k}")
            ip("-n", t.ns("sim"), "link", "set", f"site{k}", "up")
            for r in t.robots_of(k):
                _host(t.ns(r))
                _plug(t.ns(r), "lan0", lan, f"v{r}", t.robot_ip(r))
                # Multicast scouting leaves by the site LAN, the robot's only interface.
                ip("-n", t.ns(r), "route", "add", "224.0.0.0/4", "dev", "lan0")
    except Exception:
        down(t.prefix)
        raise
    log.info("sites up: %d sites x %d robots, namespaces %s-*", t.sites, t.robots_per_site,
             t.prefix)


def down(prefix: str) -> list[str]:
    """Delete every namespace of the prefix: hosts first, bridges last. Returns them."""
    gone = namespaces(prefix)
    bridges = [n for n in gone if n.endswith("-bb") or "-lan" in n]
    for ns in [n for n in gone if n not in bridges] + bridges:
        try:
            ip("netns", "del", ns)
        except NetnsError as exc:
            log.warning("%s", exc)
    left = namespaces(prefix)
    if left:
        raise NetnsError(f"namespaces left after teardown: {' '.join(left)}")
    return gone


def set_backbone(t: Sites, up_: bool) -> None:
    """Cut (or restore) the backbone: every site router's backbone link down (or up)."""
    for k in t.site_ids:
        ip("-n", t.ns(t.router(k)), "link", "set", "bb0", "up" if up_ else "down")


def netns_permitted() -> str | None:
    """None when this process can make namespaces and veths, else why not."""
    probe = "swsiteprobe-x"
    try:
        ip("netns", "add", probe)
    except NetnsError as exc:
        return str(exc)
    try:
        ip("-n", probe, "link", "add", "a0", "type", "veth", "peer", "name", "b0")
        ip("-n", probe, "link", "add", "br0", "type", "bridge")
    except NetnsError as exc:
        return str(exc)
    finally:
        ip("netns", "del", probe)
    return None
