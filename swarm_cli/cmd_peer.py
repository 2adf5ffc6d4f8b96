"""``swarm peer``: run one robot peer (see peer/node.py and docs/deploy.md)."""

from __future__ import annotations

import argparse
import logging
import signal

from peer.fleet.runtime import add_secure_arg
from peer.zenoh_args import add_zenoh_args
from swarm_cli.signals import stop_on_signals

log = logging.getLogger("swarm.peer")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "peer", help="run one robot peer on Zenoh",
        description="A robot peer: embeds its camera frames, exchanges embeddings and votes "
                    "with the other live robots, runs the consensus, publishes decisions.")
    p.add_argument("--robot", default=None,
                   help="robot id, e.g. r1 (with --secure: taken from the certificate; a "
                        "--robot that disagrees is an error)")
    p.add_argument("--fleet", default="default", help="fleet name (default: %(default)s)")
    p.add_argument("--drop", type=float, default=0.0, metavar="P",
                   help="drop each incoming message from another robot with probability P")
    p.add_argument("--seed", type=int, default=0, help="seed of the drop draws")
    p.add_argument("--weights", default=None, help="model bank (default: swarm/weights/default.pt)")
    p.add_argument("--log-json", action="store_true", help="one JSON event per line on stdout")
    p.add_argument("--deadline-ms", type=float, default=40.0,
                   help="wait for the peers' embeddings of a frame at most this long")
    p.add_argument("--vote-deadline-ms", type=float, default=40.0,
                   help="wait for the peers' votes of a frame at most this long")
    p.add_argument("--grace-ms", type=float, default=None,
                   help="wait this long for peers that did not report a human in the previous "
                        "frame (default: adapted to the observed delivery times; "
                        "= --deadline-ms: wait for every live peer)")
    p.add_argument("--summary-every", type=float, default=10.0, metavar="S",
                   help="summary event every S seconds (0: only at exit)")
    p.add_argument("--detector", choices=("geometric", "pixels"), default="geometric",
                   help="the detector feeding this robot's frames: selects the bank "
                        "swarm/weights/<detector>.pt when one exists (else default.pt, with "
                        "a warning); reported in the info JSON")
    add_secure_arg(p, "a robot")
    add_zenoh_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from peer.config import PeerConfig
    from peer.fleet.runtime import apply_secure
    from peer.zenoh_args import zenoh_config

    try:
        # The fleet's files are checked before anything else (and before any session opens).
        member = apply_secure(args, "robot", args.robot)
        robot = member.id if member is not None else args.robot
        if robot is None:
            raise ValueError("--robot is required (or --secure DIR: the certificate names it)")
        cfg = PeerConfig(robot=robot, fleet=args.fleet, drop=args.drop, seed=args.seed,
                         weights=args.weights, log_json=args.log_json,
                         deadline_ms=args.deadline_ms, vote_deadline_ms=args.vote_deadline_ms,
                         grace_ms=args.grace_ms,
                         summary_every_s=args.summary_every, detector=args.detector)
        zconf = zenoh_config(args)
    except ValueError as exc:
        log.error("%s", exc)
        return 2

    stop = stop_on_signals(lambda signum: log.info("%s: signal %d, stopping", cfg.robot, signum))

    from peer.engine import Engine
    from peer.logs import EventLog
    from peer.node import PeerNode
    from peer.perception import RuntimePerception

    try:
        perception = RuntimePerception(cfg.robot, cfg.weights, cfg.torch_threads,
                                       detector=cfg.detector)
    except (OSError, ValueError, RuntimeError) as exc:
        log.error("%s: cannot load the model bank: %s", cfg.robot, exc)
        return 2
    engine = Engine(cfg, perception, EventLog(cfg.robot, json_lines=cfg.log_json))
    try:
        return PeerNode(engine, zconf).run(stop)
    finally:
        # Stopping: a second Ctrl-C during shutdown must not turn exit 0 into a traceback.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
