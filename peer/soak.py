"""A long run with faults (``swarm soak``): the local swarm for M minutes, one peer killed and
one frozen every ``fault_every_s``, memory sampled, every fault timed.

Built on :class:`peer.launch.LocalSwarm`. Per fault period (60 s by default), at its start one
random peer is SIGKILLed and restarted at once (a crash and the supervisor bringing it back);
half-way, one random peer is frozen (SIGSTOP) for ``freeze_s`` and resumed (SIGCONT). The
draws come from ``seed``. Every ``sample_every_s`` the RSS of every process
(/proc/PID/smaps_rollup) is sampled. At the end:

- ``processes``: per process (a restarted peer is a new one, ``r2.1``), ``rss_growth``: the
  growth of its RSS from its first sample at or after minute 2 of its own life (a peer
  restarted at minute 5 is measured from minute 7) to its last one, a fraction; None when it
  lived too short for a baseline;
- ``faults``: ``kind`` (``kill`` / ``freeze``), ``robot``, ``reflected_s`` (from the fault until
  every survivor's set of live peers, the one its mode counts from, no longer holds the
  victim: its ``peers`` event with ``left``), ``recovered_s`` (from the restart or the SIGCONT
  until the victim publishes a decision again, the first ``decision`` event after it);
- ``decisions_per_s``: per minute of the run, all peers' decisions per second (and per robot);
- ``tracebacks``, ``errors``: ``Traceback`` lines and ERROR/CRITICAL log lines in every
  process's stderr, and ``error`` events.
"""

from __future__ import annotations

import logging
import re
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from peer.launch import Child, LocalSwarm, SwarmSpec, proc_memory_mib
from peer.logs import write_event_log
from sim_bridge.placement import MAX_ROBOTS

log = logging.getLogger(__name__)

ERROR_LINE = re.compile(r"\b(ERROR|CRITICAL)\b")


@dataclass(frozen=True)
class SoakConfig:
    minutes: float = 10.0
    robots: int = 4
    humans: int = 1
    drop: float = 0.3
    seed: int = 0
    port: int = 7447
    fault_every_s: float = 60.0
    freeze_s: float = 5.0
    sample_every_s: float = 10.0
    # RSS growth is measured from this age of a process on (start-up allocations excluded).
    baseline_s: float = 120.0
    weights: str | None = None
    peer_args: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.minutes > 0:
            raise ValueError(f"--minutes must be > 0, got {self.minutes}")
        if not 2 <= self.robots <= MAX_ROBOTS:
            raise ValueError(f"--robots must be within 2..{MAX_ROBOTS} for a soak (a fault needs "
                             f"survivors), got {self.robots}")
        if not 0.0 <= self.drop <= 1.0:
            raise ValueError(f"--drop must be within [0, 1], got {self.drop}")
        if not self.fault_every_s > 2 * self.freeze_s:
            raise ValueError(f"--fault-every-s ({self.fault_every_s}) must exceed twice the "
                             f"freeze ({self.freeze_s} s)")
        if not self.sample_every_s > 0 or not self.freeze_s > 0:
            raise ValueError("--sample-every-s and --freeze-s must be > 0")

    @property
    def seconds(self) -> float:
        return self.minutes * 60.0


@dataclass
class Fault:
    kind: str  # "kill" | "freeze"
    robot: str
    t: float  # unix time of the SIGKILL / SIGSTOP
    t_back: float | None = None  # unix time of the restart / SIGCONT
    survivors: list[str] = field(default_factory=list)
    victim: Child | None = None  # the process that decides again (the new one after a kill)


@dataclass
class _Samples:
    started: float
    points: list[tuple[float, float]] = field(default_factory=list)  # (unix t, rss MiB)


class Soak:
    def __init__(self, cfg: SoakConfig, log_dir: Path | None = None) -> None:
        self.cfg = cfg
        self.spec = SwarmSpec(robots=cfg.robots, humans=cfg.humans, scenario=3,
                              seconds=cfg.seconds, drop=cfg.drop, seed=cfg.seed, port=cfg.port,
                              weights=cfg.weights, peer_args=list(cfg.peer_args))
        self.swarm = LocalSwarm(self.spec, log_dir=log_dir)
        self.rng = np.random.default_rng(cfg.seed)
        self.faults: list[Fault] = []
        self.samples: dict[str, _Samples] = {}
        self.stop = threading.Event()
        self.t0 = time.time()

    # -- the run -----------------------------------------------------------------------------

    def run(self) -> dict[str, Any]:
        cfg, sw = self.cfg, self.swarm
        try:
            failed = sw.start_peers()
            if failed:
                raise RuntimeError(f"peers {failed} did not start: "
                                   f"{sw.peers[failed[0]].stderr_tail()}")
            sw.start_sim()
            t0 = self.t0 = time.time()
            self._sample()
            next_sample = t0 + cfg.sample_every_s
            next_kill = t0 + cfg.fault_every_s
            next_freeze = t0 + cfg.fault_every_s / 2
            end = t0 + cfg.seconds
            while not self.stop.is_set() and time.time() < end and sw.sim is not None \
                    and sw.sim.alive():
                now = time.time()
                if now >= next_sample:
                    self._sample()
                    next_sample += cfg.sample_every_s
                if now >= next_freeze and next_freeze + cfg.freeze_s < end:
                    self._freeze()
                    next_freeze += cfg.fault_every_s
                if now >= next_kill and next_kill + 3.0 < end:
                    self._kill()
                    next_kill += cfg.fault_every_s
                self.stop.wait(max(0.0, min(next_sample, next_freeze, next_kill,
                                            end) - time.time()))
            self._sample()
            sw.wait_sim(30)
            time.sleep(0.5)  # the last frame's decisions
        finally:
            sw.stop()
            for c in sw.children():  # beside each stderr: its JSON events, for later reading
                write_event_log(sw.log_dir / f"{c.name}.jsonl", list(c.events))
        return self.report(t0)

    def _alive_robots(self) -> list[str]:
        return [r for r, c in self.swarm.peers.items() if c.alive()]

    def _kill(self) -> None:
        robots = self._alive_robots()
        victim = str(self.rng.choice(robots))
        f = Fault("kill", victim, time.time(), survivors=[r for r in robots if r != victim])
        log.info("soak: SIGKILL %s, restarting it", victim)
        f.victim = self.swarm.restart_peer(victim)
        f.t_back = time.time()
        self.faults.append(f)

    def _freeze(self) -> None:
        robots = self._alive_robots()
        victim = str(self.rng.choice(robots))
        child = self.swarm.peers[victim]
        f = Fault("freeze", victim, time.time(), survivors=[r for r in robots if r != victim],
                  victim=child)
        log.info("soak: SIGSTOP %s for %.1f s", victim, self.cfg.freeze_s)
        child.freeze()
        try:
            self.stop.wait(self.cfg.freeze_s)
        finally:
            child.thaw()
        f.t_back = time.time()
        self.faults.append(f)

    def _sample(self) -> None:
        now = time.time()
        for c in self.swarm.children():
            if not c.alive():
                continue
            m = proc_memory_mib(c.pid)
            if m is None:
                continue
            s = self.samples.setdefault(c.name, _Samples(started=c.t_start))
            s.points.append((now, m["rss_mib"]))

    # -- the report --------------------------------------------------------------------------

    def report(self, t0: float) -> dict[str, Any]:
        cfg = self.cfg
        kids = self.swarm.children()
        procs = []
        for c in kids:
            s = self.samples.get(c.name)
            procs.append({"name": c.name, "pid": c.pid, "exit": c.p.returncode,
                          **_growth(s, cfg.baseline_s)})
        faults = [self._fault_row(f) for f in self.faults]
        tracebacks, errors = _scan_logs(kids)
        return {
            "minutes": cfg.minutes, "robots": cfg.robots, "humans": cfg.humans,
            "drop": cfg.drop, "seed": cfg.seed, "fault_every_s": cfg.fault_every_s,
            "freeze_s": cfg.freeze_s, "sample_every_s": cfg.sample_every_s,
            "processes": procs,
            "faults": faults,
            "decisions_per_s": _rates(kids, t0, cfg.seconds),
            "tracebacks": tracebacks,
            "errors": errors,
            "logs": str(self.swarm.log_dir),
        }

    def _fault_row(self, f: Fault) -> dict[str, Any]:
        by_robot = _current_children(self.swarm)
        reflected: list[float] = []
        missing = []
        for r in f.survivors:
            t_left = None
            for c in by_robot.get(r, []):
                for e in list(c.events):
                    if (e.get("event") == "peers" and e.get("left") == f.robot
                            and float(e.get("t", 0)) >= f.t):
                        t_left = float(e["t"])
                        break
                if t_left is not None:
                    break
            if t_left is None:
                missing.append(r)
            else:
                reflected.append(t_left - f.t)
        back = None
        if f.victim is not None and f.t_back is not None:
            back = next((float(e["t"]) - f.t_back for e in list(f.victim.events)
                         if e.get("event") == "decision" and float(e.get("t", 0)) >= f.t_back),
                        None)
        # Of a restart, how long the new process took to come up (its start event, after its
        # liveliness token): on a saturated machine most of recovered_s.
        started = None
        if f.kind == "kill" and f.victim is not None and f.t_back is not None:
            started = next((float(e["t"]) - f.t_back for e in list(f.victim.events)
                            if e.get("event") == "start"), None)
        return {"kind": f.kind, "robot": f.robot, "t_s": round(f.t - self.t0, 2),
                "started_s": round(started, 3) if started is not None else None,
                "reflected_s": round(max(reflected), 3) if reflected and not missing else None,
                "not_reflected_by": missing,
                "recovered_s": round(back, 3) if back is not None else None}


def _current_children(sw: LocalSwarm) -> dict[str, list[Child]]:
    out: dict[str, list[Child]] = {}
    for c in sw.children():
        robot = c.name.split(".", 1)[0]
        out.setdefault(robot, []).append(c)
    return out


def _growth(s: _Samples | None, baseline_s: float) -> dict[str, Any]:
    if s is None or not s.points:
        return {"rss_growth": None, "rss_mib": None, "samples": 0}
    base = next(((t, v) for t, v in s.points if t - s.started >= baseline_s), None)
    last = s.points[-1]
    growth = None
    if base is not None and last[0] > base[0] and base[1] > 0:
        growth = round((last[1] - base[1]) / base[1], 4)
    return {"rss_growth": growth, "rss_mib": {"first": s.points[0][1], "last": last[1],
                                              "baseline": base[1] if base else None},
            "samples": len(s.points), "lived_s": round(last[0] - s.started, 1)}


def _rates(kids: list[Child], t0: float, seconds: float) -> list[dict[str, Any]]:
    minutes = max(1, int(np.ceil(seconds / 60.0)))
    total = np.zeros(minutes)
    per: dict[str, np.ndarray] = {}
    for c in kids:
        if c.name == "sim":
            continue
        robot = c.name.split(".", 1)[0]
        arr = per.setdefault(robot, np.zeros(minutes))
        for e in list(c.events):
            if e.get("event") != "decision":
                continue
            m = int((float(e.get("t", t0)) - t0) // 60)
            if 0 <= m < minutes:
                total[m] += 1
                arr[m] += 1
    span = [min(60.0, seconds - 60.0 * m) for m in range(minutes)]
    return [{"minute": m + 1, "all": round(total[m] / span[m], 2),
             "by_robot": {r: round(a[m] / span[m], 2) for r, a in sorted(per.items())}}
            for m in range(minutes)]


def _scan_logs(kids: list[Child]) -> tuple[int, int]:
    tracebacks = errors = 0
    for c in kids:
        try:
            text = c.err_path.read_text(errors="replace")
        except OSError:
            continue
        for line in text.splitlines():
            if line.startswith("Traceback"):
                tracebacks += 1
            elif ERROR_LINE.search(line):
                errors += 1
        errors += sum(1 for e in list(c.events) if e.get("event") == "error")
    return tracebacks, errors
