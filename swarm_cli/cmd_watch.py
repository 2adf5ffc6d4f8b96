"""``swarm watch``: a live terminal view of a fleet: who is alive, modes, votes, consensus,
message rates, drops and rejections. Connect from any machine, e.g.
``swarm watch -e tcp/127.0.0.1:7447`` while ``swarm demo`` runs."""

from __future__ import annotations

import argparse
import sys

from peer.fleet.runtime import add_secure_arg
from peer.zenoh_args import add_zenoh_args
from swarm_cli.signals import stop_on_signals


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("watch", help="live view of a fleet over Zenoh",
                              description="Subscribes to swarm/<fleet>/robot/** and the "
                                          "liveliness tokens, queries every robot's info.")
    p.add_argument("--fleet", default="default")
    p.add_argument("--interval", type=float, default=1.0, help="refresh period (s)")
    p.add_argument("--once", action="store_true", help="print one snapshot and exit")
    add_secure_arg(p, "the read-only member watch")
    add_zenoh_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from peer.fleet.runtime import apply_secure
    from peer.linkwatch import LinkWatch
    from peer.watch import run_watch
    from peer.zenoh_args import open_session, zenoh_config

    try:
        apply_secure(args, "watch")
        conf = zenoh_config(args)
        session = open_session(conf)
    except ValueError as exc:
        print(f"swarm watch: {exc}", file=sys.stderr)
        return 2
    stop = stop_on_signals()
    with session:
        links = LinkWatch.for_config(session, conf, "watch").start()
        try:
            return run_watch(session, args.fleet, max(0.2, args.interval), args.once,
                             sys.stdout, stop)
        finally:
            links.stop()
