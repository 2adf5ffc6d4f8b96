"""``swarm router``: a Zenoh router with the swarm's settings (zenoh-python in router mode).

One per site: the robots of a site reach each other directly (multicast scouting on their
LAN) and everything beyond it through their site router; the site routers connect to each
other (docs/deploy.md, "Several sites"). The router holds no swarm state: it is Zenoh's own
router, configured with the swarm's short lease and, with ``--secure DIR``, the fleet's
mutual TLS and the access control of its site (docs/security.md).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import time

from peer.fleet.runtime import add_secure_arg
from peer.zenoh_args import add_zenoh_args
from swarm_cli.errors import usage_error
from swarm_cli.signals import stop_on_signals

log = logging.getLogger("swarm.router")

# The port routers listen on when neither --listen nor the config says (Zenoh's own default).
DEFAULT_LISTEN = "tcp/0.0.0.0:7447"


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "router", help="run a Zenoh router (a site router joining network segments)",
        description="A Zenoh router in this process, held open until SIGINT or SIGTERM. "
                    "Robots of a site connect to it; routers of other sites go under "
                    "--connect.")
    p.add_argument("--name", default=None,
                   help="router id for logs; with --secure the fleet member to run as "
                        "(a router enrolled with `swarm fleet init --router NAME`)")
    p.add_argument("--log-json", action="store_true",
                   help="one JSON event per line on stdout (start, links, stop)")
    p.add_argument("--links-every", type=float, default=1.0, metavar="S",
                   help="with --log-json, a links event whenever the set of linked Zenoh ids "
                        "changed, checked every S seconds (0: never)")
    add_secure_arg(p, "a site router")
    add_zenoh_args(p)
    p.set_defaults(func=run)


def _emit(name: str, event: str, **fields: object) -> None:
    print(json.dumps({"t": round(time.time(), 3), "router": name, "event": event, **fields}),
          flush=True)


def _linked(session) -> tuple[list[str], list[str]]:
    try:
        return (sorted(str(z) for z in session.info.routers_zid()),
                sorted(str(z) for z in session.info.peers_zid()))
    except Exception:  # the session is closing
        return [], []


def run(args: argparse.Namespace) -> int:
    from peer.fleet.runtime import apply_secure
    from peer.zenoh_args import get_json, open_session, zenoh_config

    try:
        if args.secure and not args.name:
            raise ValueError("--secure: name the router member to run as with --name")
        if args.mode not in (None, "router"):
            raise ValueError(f"--mode {args.mode}: a router runs in mode router")
        member = apply_secure(args, "router", args.name)
        name = member.id if member else (args.name or "router")
        args.mode = "router"  # whatever the config file says: this command is a router
        if os.environ.get("RUST_LOG"):  # Zenoh's own logs on stderr, as zenohd has them
            import zenoh

            zenoh.init_log_from_env_or("error")
        zconf = zenoh_config(args)
        if not get_json(zconf, "listen/endpoints") or isinstance(
                get_json(zconf, "listen/endpoints"), dict):
            zconf.insert_json5("listen/endpoints", json.dumps([DEFAULT_LISTEN]))
        session = open_session(zconf)
    except (ValueError, OSError) as exc:
        return usage_error("router", str(exc))
    stop = stop_on_signals(lambda signum: log.info("%s: signal %d, stopping", name, signum))
    with session:
        zid = str(session.info.zid())
        listen = get_json(zconf, "listen/endpoints")
        log.info("%s: router %s listening on %s", name, zid, listen)
        if args.log_json:
            _emit(name, "start", zid=zid, listen=listen,
                  connect=get_json(zconf, "connect/endpoints"))
        last: tuple[list[str], list[str]] | None = None
        every = args.links_every if args.log_json and args.links_every > 0 else None
        while not stop.wait(every if every else 3600.0):
            now = _linked(session)
            if now != last:
                _emit(name, "links", routers=now[0], peers=now[1])
                last = now
    if args.log_json:
        _emit(name, "stop")
    log.info("%s: stopped", name)
    return 0
