"""``swarm plot timeline LOG...``: active model and robots per decision over time, from peers'
JSON logs (``swarm peer --log-json > r1.jsonl``, or the loss study's ``--out DIR/logs``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("plot", help="draw figures from logs")
    sub = p.add_subparsers(dest="what", required=True, metavar="WHAT")
    q = sub.add_parser("timeline", help="mode timeline from peers' JSON log lines")
    q.add_argument("logs", nargs="+", type=Path, metavar="LOG")
    q.add_argument("--out", type=Path, default=Path("timeline.png"), help="PNG to write")
    q.add_argument("--human", type=int, default=None, help="worker id (default: the first)")
    q.add_argument("--robot", default=None, help="robot id (default: the first)")
    q.add_argument("--title", default="")
    q.set_defaults(func=run_timeline)


def run_timeline(args: argparse.Namespace) -> int:
    from swarm.studies.figures import plot_timeline
    from swarm.studies.timeline import read_logs

    missing = [str(p) for p in args.logs if not p.is_file()]
    if missing:
        print(f"swarm plot timeline: no such file: {', '.join(missing)}", file=sys.stderr)
        return 2
    tl = read_logs(args.logs)
    if not tl.points:
        print(f"swarm plot timeline: no decision lines in the logs ({tl.skipped} malformed)",
              file=sys.stderr)
        return 2
    path = plot_timeline(tl, args.out, args.title, args.human, args.robot)
    print(f"wrote {path} ({len(tl.points)} decisions of {len(tl.robots())} robots, "
          f"{tl.skipped} malformed lines skipped)")
    return 0
