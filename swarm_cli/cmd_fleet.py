"""``swarm fleet init|add|remove|show``: the fleet CA, member certificates and their Zenoh
configs (peer/fleet/, docs/security.md)."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "fleet", help="fleet certificates and access control (secure fleets)",
        description="Make a fleet CA and one certificate, key and complete Zenoh config "
                    "(mutual TLS, access control) per member: every robot, sim, watch.")
    sub = p.add_subparsers(dest="fleet_command", required=True, metavar="ACTION")
    init = sub.add_parser("init", help="a new fleet: CA + every member")
    init.add_argument("dir", type=Path, metavar="DIR")
    init.add_argument("--robots", nargs="+", required=True, metavar="ID")
    _san_args(init, "every member certificate")
    init.add_argument("--fleet", default="default", help="the <fleet> of the keys")
    init.add_argument("--days", type=int, default=365, help="member certificate validity")
    init.add_argument("--ca-days", type=int, default=3650, help="CA certificate validity")
    init.add_argument("--no-verify-name", action="store_true",
                      help="do not check the SANs of the peer dialled (robots on DHCP "
                           "addresses; the CA and the access control still apply)")
    init.add_argument("--router", nargs="+", default=[], metavar="NAME",
                      help="the router variant: site router members (DIR/NAME/zenoh.json5 for "
                           "zenohd -c, mode router, listening on tls/0.0.0.0:7447)")
    init.add_argument("--connect", nargs="+", default=[], metavar="ENDPOINT",
                      help="the router variant: every other member is a Zenoh client of these "
                           "routers (tls/HOST:7447) instead of a scouting peer")
    init.add_argument("--install-dir", default=None, metavar="PATH",
                      help="where DIR will be on the members' machines (e.g. "
                           "/etc/swarm/fleet): the configs name the PEM files there")
    init.set_defaults(func=run_init)
    add = sub.add_parser("add", help="enrol one more robot; rewrites every member's config")
    add.add_argument("dir", type=Path, metavar="DIR")
    add.add_argument("robot", metavar="ID")
    _san_args(add, "its certificate (default: the fleet's)", default=None)
    add.add_argument("--days", type=int, default=None)
    add.set_defaults(func=run_add)
    rm = sub.add_parser("remove", help="retire a robot; rewrites every member's config")
    rm.add_argument("dir", type=Path, metavar="DIR")
    rm.add_argument("robot", metavar="ID")
    rm.set_defaults(func=run_remove)
    show = sub.add_parser("show", help="members, certificate fingerprints, expiry dates")
    show.add_argument("dir", type=Path, metavar="DIR")
    show.add_argument("--json", action="store_true", help="print JSON")
    show.set_defaults(func=run_show)


def _san_args(p: argparse.ArgumentParser, where: str, default: object = "fleet") -> None:
    from peer.fleet.certs import DEFAULT_SANS_DNS, DEFAULT_SANS_IP

    p.add_argument("--ip", nargs="+", metavar="ADDR",
                   default=list(DEFAULT_SANS_IP) if default else None,
                   help=f"IP addresses in {where} (default: 127.0.0.1)")
    p.add_argument("--dns", nargs="+", metavar="NAME",
                   default=list(DEFAULT_SANS_DNS) if default else None,
                   help=f"DNS names in {where} (default: localhost)")


def _fail(exc: Exception) -> int:
    print(f"swarm fleet: {exc}", file=sys.stderr)
    return 2


def run_init(args: argparse.Namespace) -> int:
    from peer.fleet.store import FleetSpec, init_fleet

    try:
        spec = FleetSpec(fleet=args.fleet, ips=tuple(args.ip), dns=tuple(args.dns),
                         days=args.days, ca_days=args.ca_days,
                         verify_name=not args.no_verify_name, connect=tuple(args.connect),
                         install_dir=args.install_dir)
        init_fleet(args.dir, list(args.robots), spec, routers=list(args.router))
    except ValueError as exc:
        return _fail(exc)
    root = args.dir.resolve()
    print(f"fleet {spec.fleet} in {root}: CA {root / 'ca.pem'}; members "
          f"{', '.join(m.id for m in spec.members)}")
    print(f"keep {root / 'ca-key.pem'} offline: it is needed to enrol, never at run time")
    return 0


def run_add(args: argparse.Namespace) -> int:
    from peer.fleet.store import add_robot

    try:
        spec = add_robot(args.dir, args.robot, tuple(args.ip) if args.ip else None,
                         tuple(args.dns) if args.dns else None, args.days)
    except ValueError as exc:
        return _fail(exc)
    print(f"enrolled {args.robot}; rewrote the configs of "
          f"{', '.join(m.id for m in spec.members)} (restart running members to apply)")
    return 0


def run_remove(args: argparse.Namespace) -> int:
    from peer.fleet.store import remove_robot

    try:
        spec = remove_robot(args.dir, args.robot)
    except ValueError as exc:
        return _fail(exc)
    print(f"retired {args.robot}; rewrote the configs of "
          f"{', '.join(m.id for m in spec.members)} (restart running members to apply)")
    return 0


def run_show(args: argparse.Namespace) -> int:
    from peer.fleet.store import show_fleet

    try:
        spec, rows = show_fleet(args.dir)
    except ValueError as exc:
        return _fail(exc)
    if args.json:
        print(json.dumps({"fleet": spec.fleet, "dir": str(args.dir.resolve()),
                          "members": [asdict(r) for r in rows]}, indent=2))
        return 0
    print(f"fleet {spec.fleet} in {args.dir.resolve()}")
    print(f"{'member':<8} {'role':<6} {'expires (UTC)':<20} {'days':>7}  "
          f"{'SANs':<24} sha256 fingerprint")
    for r in rows:
        print(f"{r.member:<8} {r.role:<6} {r.not_after[:19].replace('T', ' '):<20} "
              f"{r.days_left:>7.1f}  {','.join(r.sans) or '-':<24} {r.fingerprint}")
    return 0
