"""Run the sites: robots, site routers and the sim in their namespaces; the site test.

The test (``deploy/sites-test.sh S N --json PATH [--secure]``):

1. the robots start with no router: each must find its own site's robots by multicast and
   none of another site (``multicast_isolated``);
2. the site routers start; every robot must see all the others (through the routers);
3. the sim starts (one client session per site router, frames through the robot's own site
   router) and the run goes through three phases: joined, partitioned (every router's
   backbone link down), healed (back up);
4. the JSON reports per phase the cross-site decisions, the modes, the robots that stalled,
   and the time from the cut to the last cross-site decision and from the heal to the first.

Processes are ``peer.launch.Child`` (stopped by pid: SIGINT, then SIGKILL), wrapped in
``ip netns exec``; the namespaces are deleted in a ``finally``.
"""

from __future__ import annotations

import json
import logging
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from peer.launch import Child, child_env
from peer.logs import write_event_log
from peer.sites import metrics, netns, zconf
from peer.sites.topology import Sites

log = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parents[2]
LAYOUT_12 = ROOT / "deploy" / "sites" / "layout-12.json"
DEFAULT_LAYOUT_MAX = 6  # robots the shipped default layout places


class SitesError(RuntimeError):
    """The run could not get to where it measures (a process did not start, no links)."""


@dataclass
class Phases:
    joined_s: float = 10.0
    partitioned_s: float = 10.0
    healed_s: float = 10.0
    # The partitioned phase starts at the cut, but counts cross-site decisions only from
    # settle_s later: membership follows a cut within the lease (1 s), and a decision on
    # votes that crossed just before the cut is no failure. cut_s says when the last one was.
    settle_s: float = 1.0
    rate_hz: float = 10.0
    # Bound of every wait for processes and links (s).
    start_timeout_s: float = 240.0

    def __post_init__(self) -> None:
        for name in ("joined_s", "partitioned_s", "healed_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")
        if not 0 <= self.settle_s < self.partitioned_s:
            raise ValueError("settle_s must be in [0, partitioned_s)")


class SitesRun:
    """The processes of one run; ``stop()`` ends them all (by pid)."""

    def __init__(self, t: Sites, run_dir: Path, secure_dir: Path | None = None,
                 weights: str | None = None,
                 spawn: Callable[[str, list[str]], Any] | None = None,
                 layout: str | None = None) -> None:
        """``spawn(name, argv)`` starts a process (default: a :class:`Child` whose JSON
        events this object reads); ``python -m peer.sites up`` starts them detached.
        ``layout``: the sim's (default: the shipped one, or the 12-robot one beyond 6)."""
        self.spawn = spawn
        self.layout = layout
        self.t = t
        self.run_dir = run_dir
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.secure_dir = secure_dir
        self.weights = weights
        self.robots: dict[str, Child] = {}
        self.routers: dict[str, Child] = {}
        self.sim: Child | None = None
        self.env = child_env(ROOT)
        self.env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        if secure_dir is not None:
            self.members = zconf.secure_configs(t, secure_dir, run_dir / "members")
        else:
            self.members = zconf.plain_configs(t, run_dir / "conf")

    def _zargs(self, member: str) -> list[str]:
        flag = "--secure" if self.secure_dir is not None else "--config"
        return [flag, str(self.members[member])]

    def child(self, name: str, ns: str, argv: list[str]) -> Any:
        """``python -m ARGV...`` in namespace ``ns`` of the topology, started by ``spawn``."""
        full = ["ip", "netns", "exec", self.t.ns(ns), sys.executable, "-m", *argv]
        if self.spawn is not None:
            return self.spawn(name, full)
        return Child(name, full, None, self.run_dir, self.env)

    def start_robots(self) -> None:
        for i, r in enumerate(self.t.robots):
            argv = ["swarm_cli.main", "peer", "--robot", r, "--log-json", "--seed", str(i),
                    "--summary-every", "0", *self._zargs(r)]
            if self.weights:
                argv += ["--weights", self.weights]
            self.robots[r] = self.child(r, r, argv)

    def start_routers(self) -> None:
        for name in self.t.routers:
            self.routers[name] = self.child(name, name, [
                "swarm_cli.main", "router", "--name", name, "--log-json", *self._zargs(name)])

    def start_sim(self, seconds: float, rate_hz: float, truth_log: Path) -> None:
        t = self.t
        scheme = "tls" if self.secure_dir is not None else "tcp"
        n = len(t.robots)
        layout = self.layout or ("default" if n <= DEFAULT_LAYOUT_MAX else str(LAYOUT_12))
        argv = ["swarm_cli.main", "sim", "--robots", str(n), "--layout", layout, "--seconds",
                str(seconds), "--rate", str(rate_hz), "--wait-robots", str(n), "--wait-s", "60",
                "--truth-log", str(truth_log), "--mode", "client", "--no-multicast-scouting",
                "--connect", t.endpoint(t.router_sim_ip(1), scheme),
                "--cfg", "listen/endpoints:[]"]
        for k in t.site_ids[1:]:
            argv += ["--site-connect",
                     ",".join(t.robots_of(k)) + "=" + t.endpoint(t.router_sim_ip(k), scheme)]
        if self.secure_dir is not None:
            argv += ["--secure", str(self.members["sim"])]
        self.sim = self.child("sim", "sim", argv)

    def children(self) -> list[Child]:
        return [*([self.sim] if self.sim else []), *self.robots.values(), *self.routers.values()]

    def stop(self) -> None:
        """The sim and the robots first (they close their links to live routers), then the
        routers. A child that outlives SIGINT and SIGKILL is logged, not raised: the
        namespaces must be deleted whatever happens (Child.stop never raises)."""
        first = [*([self.sim] if self.sim else []), *self.robots.values()]
        for group in (first, list(self.routers.values())):
            for c in group:
                if c is not None:
                    c.interrupt()
            for c in group:
                if c is not None:
                    c.stop(10.0)

    # -- waits (each bounded, on the children's events)
    def wait_started(self, children: dict[str, Child], kind: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        for name, c in children.items():
            if c.wait_event(kind, max(0.1, deadline - time.monotonic())) is None:
                raise SitesError(f"{name} did not start: {c.stderr_tail(600)}")

    def wait_views(self, want: dict[str, set[str]], timeout_s: float) -> dict[str, set[str]]:
        """Until every robot's membership is ``want[robot]`` (or the timeout): the views."""
        deadline = time.monotonic() + timeout_s
        while True:
            views = {r: self.view(r) for r in self.robots}
            if all(views[r] == want[r] for r in want) or time.monotonic() > deadline:
                return views
            time.sleep(0.2)

    def view(self, robot: str) -> set[str]:
        peers = self.robots[robot].kind("peers")
        return set(peers[-1]["alive"]) if peers else set()

    def ever_seen(self, robot: str) -> set[str]:
        return {p for e in self.robots[robot].kind("peers") for p in e["alive"]}

    def dump_events(self, path: Path) -> None:
        """Every child's JSON events, one per line, for a look after the run."""
        rows = []
        for c in self.children():
            with c.cv:
                rows += [{"child": c.name, **e} for e in c.events]
        write_event_log(path, rows)

    def peers_events(self) -> dict[str, list[dict[str, Any]]]:
        return {r: c.kind("peers") for r, c in self.robots.items()}

    def decisions(self) -> list[dict[str, Any]]:
        return [e for c in self.robots.values() for e in c.kind("decision")]


def _read_truth(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            continue  # the last line may be half-written
    return out


def _wait_first_frame(path: Path, sim: Child, timeout_s: float) -> float:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = _read_truth(path)
        if got:
            return float(got[0]["ts"])
        if not sim.alive():
            raise SitesError(f"the sim exited before its first frame: {sim.stderr_tail(800)}")
        time.sleep(0.1)
    raise SitesError(f"no frame from the sim within {timeout_s:g} s")


def site_test(t: Sites, run_dir: Path, ph: Phases, secure: bool = False,
              weights: str | None = None, layout: str | None = None) -> dict[str, Any]:
    """Build the sites, run the phases, tear everything down; the report (issue #19)."""
    run_dir = run_dir.resolve()
    run_dir.mkdir(parents=True, exist_ok=True)
    fleet_dir = None
    if secure:
        fleet_dir = make_fleet(t, run_dir / "fleet")
    netns.down(t.prefix)  # what a killed earlier run left
    netns.up(t)
    run = None
    try:
        run = SitesRun(t, run_dir, fleet_dir, weights, layout=layout)
        report = _phases(run, ph, run_dir)
        if secure:
            from peer.sites.spoof import spoof_check

            report["spoof"] = spoof_check(run)
        return report
    finally:
        try:
            if run is not None:
                run.stop()
        finally:
            netns.down(t.prefix)


def make_fleet(t: Sites, root: Path) -> Path:
    import shutil

    from peer.fleet.store import FleetSpec, init_fleet

    shutil.rmtree(root, ignore_errors=True)
    init_fleet(root, t.robots, FleetSpec(ips=tuple(t.all_ips), dns=("localhost",), days=1),
               routers=t.routers)
    return root


def _phases(run: SitesRun, ph: Phases, run_dir: Path) -> dict[str, Any]:
    t = run.t
    mates = {r: set(t.robots_of(t.site_of(r))) - {r} for r in t.robots}
    everyone = {r: set(t.robots) - {r} for r in t.robots}
    run.start_robots()
    run.wait_started(run.robots, "start", ph.start_timeout_s)
    alone = run.wait_views(mates, 20.0)
    found_mates = all(alone[r] == mates[r] for r in t.robots)
    leaked = {r: sorted(run.ever_seen(r) - mates[r]) for r in t.robots}
    isolated = found_mates and not any(leaked.values())
    log.info("without routers: mates found %s, other sites seen %s", found_mates,
             {r: v for r, v in leaked.items() if v} or "none")

    run.start_routers()
    run.wait_started(run.routers, "start", ph.start_timeout_s)
    joined = run.wait_views(everyone, 30.0)
    short = {r: sorted(everyone[r] - joined[r]) for r in t.robots if joined[r] != everyone[r]}
    if short:
        raise SitesError(f"through the routers some robots miss others: {short}")

    truth_path = run_dir / "truth.jsonl"
    truth_path.unlink(missing_ok=True)  # an earlier run's
    total = ph.joined_s + ph.partitioned_s + ph.healed_s + 1.0
    run.start_sim(total, ph.rate_hz, truth_path)
    assert run.sim is not None
    t0 = _wait_first_frame(truth_path, run.sim, 90.0)
    stop = threading.Event()
    stop.wait(max(0.0, t0 + ph.joined_s - time.time()))
    t_cut = time.time()
    netns.set_backbone(t, False)
    stop.wait(max(0.0, t_cut + ph.partitioned_s - time.time()))
    t_heal = time.time()
    netns.set_backbone(t, True)
    run.sim.p.wait(total + 30.0)
    t_end = time.time()
    stop.wait(0.5)  # the robots' last events (written at most 250 ms after)
    decisions = run.decisions()
    run.dump_events(run_dir / "events.jsonl")
    truth = _read_truth(truth_path)
    windows = [(metrics.Window("joined", t0, t_cut), None),
               (metrics.Window("partitioned", t_cut, t_heal), t_cut + ph.settle_s),
               (metrics.Window("healed", t_heal, t_end), None)]
    phases = [metrics.phase_report(w, decisions, truth, t.site_of, t.robots, ph.rate_hz,
                                   cross_from=since) for w, since in windows]
    cut_s, heal_s = metrics.cut_and_heal(decisions, t.site_of, t_cut, t_heal)
    peers = run.peers_events()
    membership = {"cut_s": metrics.membership_settled(peers, mates, t_cut),
                  "heal_s": metrics.membership_settled(peers, everyone, t_heal)}
    return {"sites": t.sites, "robots_per_site": t.robots_per_site,
            "multicast_isolated": isolated, "phases": phases, "cut_s": cut_s, "heal_s": heal_s,
            "settle_s": ph.settle_s, "t_cut": round(t_cut, 3), "t_heal": round(t_heal, 3),
            "frames": len(truth), "rate_hz": ph.rate_hz,
            "sim_behind_s": metrics.sim_behind(truth, ph.rate_hz), "membership": membership,
            "secure": run.secure_dir is not None, "cut": "backbone links down"}
