"""``python -m peer.sites``: what deploy/sites-netns.sh and deploy/sites-test.sh run.

    up S N [--seconds S] [--secure] [--run DIR]   build the sites, start every process
                                                  (detached; logs and pids in DIR)
    down [--run DIR]                              stop them (by pid), delete the namespaces
    cut | heal                                    backbone links down / up
    test S N --json PATH [--secure] [--phase-s S] the joined / partitioned / healed test
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from peer.sites import netns
from peer.sites.topology import Sites

log = logging.getLogger("peer.sites")
DEFAULT_RUN = "/tmp/swarm-sites"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m peer.sites", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", default=DEFAULT_RUN, help="logs, configs, pids (default %(default)s)")
    p.add_argument("--prefix", default="swsite", help="namespace name prefix")
    sub = p.add_subparsers(dest="cmd", required=True)
    for name in ("up", "test"):
        q = sub.add_parser(name)
        q.add_argument("sites", type=int)
        q.add_argument("robots_per_site", type=int)
        q.add_argument("--secure", action="store_true",
                       help="as a secure fleet (made in RUN/fleet): mutual TLS, access control")
        q.add_argument("--weights", default=None)
        if name == "up":
            q.add_argument("--seconds", type=float, default=60.0, help="sim episode length")
        else:
            q.add_argument("--json", required=True, metavar="PATH")
            q.add_argument("--phase-s", type=float, default=10.0,
                           help="length of each phase (default %(default)s)")
            q.add_argument("--rate", type=float, default=10.0, help="sim frames per second")
    sub.add_parser("down")
    sub.add_parser("cut")
    sub.add_parser("heal")
    return p


def _topology(run: Path) -> Sites:
    d = json.loads((run / "sites.json").read_text())
    return Sites(d["sites"], d["robots_per_site"], d["prefix"])


def up(args: argparse.Namespace) -> int:
    from peer.sites.run import SitesRun, make_fleet

    t = Sites(args.sites, args.robots_per_site, args.prefix)
    run = Path(args.run).resolve()
    run.mkdir(parents=True, exist_ok=True)
    if netns.namespaces(t.prefix):
        raise netns.NetnsError(f"{t.prefix}-* namespaces exist: run down first")
    (run / "sites.json").write_text(json.dumps(
        {"sites": t.sites, "robots_per_site": t.robots_per_site, "prefix": t.prefix}))
    fleet = make_fleet(t, run / "fleet") if args.secure else None
    netns.up(t)
    pids: dict[str, int] = {}

    def detached(name: str, argv: list[str]) -> None:
        """Outlives this command: stdout and stderr to files, its own session; by pid."""
        with open(run / f"{name}.log", "wb") as out, open(run / f"{name}.err", "wb") as err:
            p = subprocess.Popen(argv, stdout=out, stderr=err, env=sr.env,
                                 start_new_session=True)
        pids[name] = p.pid

    sr = SitesRun(t, run, fleet, args.weights, spawn=detached)
    sr.start_routers()
    sr.start_robots()
    sr.start_sim(args.seconds, 10.0, run / "truth.jsonl")
    (run / "pids.json").write_text(json.dumps(pids))
    print(f"up: {t.sites} sites x {t.robots_per_site} robots{' (secure)' if fleet else ''}; "
          f"namespaces {t.prefix}-*; logs in {run}")
    return 0


def down(args: argparse.Namespace) -> int:
    run = Path(args.run)
    pids_path = run / "pids.json"
    if pids_path.exists():
        pids = json.loads(pids_path.read_text())
        for pid in pids.values():
            with contextlib.suppress(ProcessLookupError):
                os.kill(int(pid), signal.SIGINT)
        deadline = time.monotonic() + 5.0
        for pid in pids.values():
            while time.monotonic() < deadline and _alive(int(pid)):
                time.sleep(0.1)
            with contextlib.suppress(ProcessLookupError):
                os.kill(int(pid), signal.SIGKILL)
        pids_path.unlink()
    prefix = _topology(run).prefix if (run / "sites.json").exists() else args.prefix
    gone = netns.down(prefix)
    print(f"down: {len(gone)} namespaces deleted")
    return 0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)
    return True


def test(args: argparse.Namespace) -> int:
    from peer.sites.run import Phases, site_test

    t = Sites(args.sites, args.robots_per_site, args.prefix)
    ph = Phases(joined_s=args.phase_s, partitioned_s=args.phase_s, healed_s=args.phase_s,
                rate_hz=args.rate)
    report = site_test(t, Path(args.run), ph, secure=args.secure, weights=args.weights)
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))
    return 0


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: "
                        "%(message)s")
    args = _parser().parse_args(argv)
    if os.geteuid() != 0:
        print("peer.sites: needs root (ip netns)", file=sys.stderr)
        return 2
    try:
        if args.cmd == "up":
            return up(args)
        if args.cmd == "down":
            return down(args)
        if args.cmd in ("cut", "heal"):
            netns.set_backbone(_topology(Path(args.run)), args.cmd == "heal")
            print(f"{args.cmd}: backbone {'up' if args.cmd == 'heal' else 'down'}")
            return 0
        return test(args)
    except (netns.NetnsError, ValueError, OSError) as exc:
        print(f"peer.sites {args.cmd}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
