"""``swarm soak``: the local swarm for M minutes with a peer killed and one frozen every minute.

Every ``--fault-every-s`` (60) one random peer is SIGKILLed and restarted at once, and half-way
one is frozen for ``--freeze-s`` (5) with SIGSTOP/SIGCONT; the RSS of every process is sampled
every ``--sample-every-s`` (10). The JSON (``--json``) holds per process ``rss_growth`` (minute
2 of its life to its last sample), every fault with ``reflected_s`` and ``recovered_s``, the
decisions per second per minute, and the ``tracebacks`` and ``errors`` in all logs
(peer/soak.py).
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
from pathlib import Path
from typing import Any

from swarm_cli.errors import check_output_file, usage_error

log = logging.getLogger("swarm.soak")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("soak", help="a long local run with kills and freezes",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--robots", type=int, default=4)
    p.add_argument("--humans", type=int, default=1)
    p.add_argument("--drop", type=float, default=0.3, help="loss probability per message")
    p.add_argument("--seed", type=int, default=0, help="seed of the victims and of the run")
    p.add_argument("--port", type=int, default=7447, help="r1 listens on tcp/127.0.0.1:PORT")
    p.add_argument("--fault-every-s", type=float, default=60.0, metavar="S",
                   help="a kill every S seconds, a freeze half-way between (default 60)")
    p.add_argument("--freeze-s", type=float, default=5.0, metavar="S")
    p.add_argument("--sample-every-s", type=float, default=10.0, metavar="S")
    p.add_argument("--baseline-s", type=float, default=120.0, metavar="S",
                   help="RSS growth from this age of each process on (default 120)")
    p.add_argument("--weights", default=None, help="model bank (default: packaged)")
    p.add_argument("--log-dir", type=Path, default=None, metavar="DIR",
                   help="keep every process's stderr here (default: a temporary folder)")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the report")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from peer.launch import port_free
    from peer.soak import Soak, SoakConfig

    try:
        cfg = SoakConfig(minutes=args.minutes, robots=args.robots, humans=args.humans,
                         drop=args.drop, seed=args.seed, port=args.port,
                         fault_every_s=args.fault_every_s, freeze_s=args.freeze_s,
                         sample_every_s=args.sample_every_s, baseline_s=args.baseline_s,
                         weights=args.weights)
        if args.json is not None:
            check_output_file("--json", args.json)
    except ValueError as exc:
        return usage_error("soak", str(exc))
    if not port_free(args.port):
        return usage_error("soak", f"127.0.0.1:{args.port} is in use; pick another --port")
    soak = Soak(cfg, args.log_dir)
    old = signal.signal(signal.SIGINT, lambda *_: soak.stop.set())
    try:
        print(f"soak: {cfg.robots} peers + sim, {cfg.minutes:g} min, drop {cfg.drop}, a kill "
              f"every {cfg.fault_every_s:g} s and a {cfg.freeze_s:g} s freeze between; logs in "
              f"{soak.swarm.log_dir}", flush=True)
        report = soak.run()
    finally:
        signal.signal(signal.SIGINT, old)
    print(format_report(report))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2))
        print(f"wrote {args.json}")
    return 0


def format_report(r: dict[str, Any]) -> str:
    lines = ["fault | robot | at s | reflected s | recovered s", "---|---|---|---|---"]
    for f in r["faults"]:
        lines.append(f"{f['kind']} | {f['robot']} | {f['t_s']} | {f['reflected_s']} | "
                     f"{f['recovered_s']}")
    growth = [p["rss_growth"] for p in r["processes"] if p["rss_growth"] is not None]
    rates = " ".join(str(m["all"]) for m in r["decisions_per_s"])
    lines += ["", f"processes {len(r['processes'])}; RSS growth max "
              f"{max(growth) if growth else None} over {len(growth)} with a baseline; "
              f"decisions/s per minute: {rates}; tracebacks {r['tracebacks']}, errors "
              f"{r['errors']}"]
    return "\n".join(lines)


