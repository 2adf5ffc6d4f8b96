"""Start a local swarm on loopback: N ``swarm peer`` processes and one ``swarm sim``.

Used by ``swarm demo`` and ``swarm bench``. Peer r1 listens on tcp/127.0.0.1:<port> (outside
tools connect there); the other peers and the sim listen on an ephemeral loopback port and
connect to it; Zenoh's gossip then meshes the peers directly. Multicast scouting is off, so
nothing leaves the machine. With ``SwarmSpec.secure`` (a fleet folder of ``swarm fleet init``)
every child joins as its fleet member (``--secure``) and every endpoint is ``tls/``. Each
child's stdout (JSON events) is read on its own thread; children are stopped by pid (SIGINT,
then SIGKILL after a grace period). The tests' processes are :class:`Child` too (one
supervisor), and :func:`sim_bridge.bridge.paced_frames` paces every frame source.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from peer.thread_cpu import stat_cpu_s

log = logging.getLogger(__name__)

LOOP = "127.0.0.1"


def loop_endpoint(port: int, scheme: str = "tcp") -> str:
    return f"{scheme}/{LOOP}:{port}"


def free_port() -> int:
    """A loopback TCP port nobody listens on now (the kernel's pick)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOP, 0))
        return int(s.getsockname()[1])


def child_env(root: Path | None = None) -> dict[str, str]:
    """This environment with ``root`` (default: where this code lives) first on PYTHONPATH,
    so that children import the same packages, and unbuffered output."""
    env = dict(os.environ)
    root = root or Path(__file__).resolve().parents[1]
    env["PYTHONPATH"] = str(root) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def port_free(port: int) -> bool:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        # As a listener would: a port left in TIME_WAIT by a previous run is free to reuse.
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((LOOP, port))
        except OSError:
            return False
    return True


def proc_memory_mib(pid: int) -> dict[str, float] | None:
    """``Rss`` and ``Pss`` of a live process in MiB, from /proc/PID/smaps_rollup (PSS shares
    the pages several processes map, the interpreter's and the libraries', among them: the
    sum over processes is what they take together). None when it is gone or unreadable."""
    try:
        text = Path(f"/proc/{pid}/smaps_rollup").read_text()
    except OSError:
        return None
    out: dict[str, float] = {}
    for line in text.splitlines():
        key, _, rest = line.partition(":")
        if key in ("Rss", "Pss") and rest.strip().endswith("kB"):
            out[key.lower() + "_mib"] = round(int(rest.split()[0]) / 1024.0, 2)
    return out or None


def proc_cpu_s(pid: int) -> float | None:
    """User + system CPU seconds a live process has used so far (/proc/PID/stat)."""
    got = stat_cpu_s(Path(f"/proc/{pid}/stat"))
    return None if got is None else round(got[1], 2)


class Child:
    """A child process; its JSON stdout lines go to ``events`` (and to ``on_event``).

    ``unique_log``: the stderr file's name carries the start time, so that a child restarted
    under the same name keeps the first one's log. ``stamp_rx``: each event gets ``"_rx"``,
    the wall-clock time it was read (tests compare it with their own clock).
    """

    def __init__(self, name: str, argv: list[str], on_event: Callable[[str, dict], None] | None,
                 log_dir: Path, env: dict[str, str] | None = None, *, cwd: Path | None = None,
                 unique_log: bool = False, stamp_rx: bool = False, nice: int = 0) -> None:
        self.name = name
        self.argv = argv
        stem = f"{name}-{int(time.time() * 1000)}" if unique_log else name
        self.err_path = log_dir / f"{stem}.err"
        self._err = open(self.err_path, "wb")  # noqa: SIM115 - closed in stop()
        self._stamp_rx = stamp_rx
        self.p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=self._err, text=True,
                                  env=env, cwd=None if cwd is None else str(cwd))
        self.pid = self.p.pid
        if nice > 0:
            # Set before the child's interpreter is up, so every thread it starts inherits it
            # (Linux's nice value is per thread). Raising one's own children's is unprivileged.
            with contextlib.suppress(OSError):
                os.setpriority(os.PRIO_PROCESS, self.pid,
                               os.getpriority(os.PRIO_PROCESS, 0) + nice)
        self.t_start = time.time()  # unix time it was started (for its age)
        self._interrupted = False
        self.on_event = on_event
        self.events: list[dict[str, Any]] = []
        self.cv = threading.Condition()
        self.reader = threading.Thread(target=self._read, daemon=True, name=f"read-{name}")
        self.reader.start()

    def _read(self) -> None:
        assert self.p.stdout is not None
        for line in self.p.stdout:
            try:
                ev = json.loads(line)
            except ValueError:
                continue
            if not isinstance(ev, dict):
                continue
            if self._stamp_rx:
                ev["_rx"] = time.time()
            with self.cv:
                self.events.append(ev)
                self.cv.notify_all()
            if self.on_event is not None:
                # A printing hiccup must not stop the reader.
                with contextlib.suppress(Exception):
                    self.on_event(self.name, ev)
        with self.cv:
            self.cv.notify_all()

    def wait_event(self, kind: str, timeout: float) -> dict[str, Any] | None:
        deadline = time.monotonic() + timeout
        with self.cv:
            while True:
                for ev in self.events:
                    if ev.get("event") == kind:
                        return ev
                left = deadline - time.monotonic()
                if left <= 0 or (self.p.poll() is not None and not self.reader.is_alive()):
                    return None
                self.cv.wait(min(left, 0.25))

    def wait_for(self, pred: Callable[[list[dict[str, Any]]], Any], timeout: float) -> Any:
        """Wait until ``pred(events)`` is truthy and return it; TimeoutError after ``timeout``
        s, RuntimeError if the child exited first (both with the tail of its stderr)."""
        deadline = time.monotonic() + timeout
        with self.cv:
            while True:
                got = pred(self.events)
                if got:
                    return got
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"{self.name}: condition not met in {timeout}s; "
                                       f"stderr tail: {self.stderr_tail()}")
                if self.p.poll() is not None and not self.reader.is_alive():
                    raise RuntimeError(f"{self.name} exited {self.p.returncode}: "
                                       f"{self.stderr_tail()}")
                self.cv.wait(min(left, 0.2))

    def kind(self, event: str) -> list[dict[str, Any]]:
        """The events of one kind read so far."""
        with self.cv:
            return [e for e in self.events if e.get("event") == event]

    def signal(self, sig: int) -> None:
        """Send ``sig`` to this child (by pid) if it still runs."""
        if self.p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, sig)

    def alive(self) -> bool:
        return self.p.poll() is None

    def interrupt(self) -> None:
        """SIGINT, once: a second one could land while the child is already shutting down."""
        if not self._interrupted and self.p.poll() is None:
            self._interrupted = True
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGINT)

    def kill(self, timeout_s: float = 5.0) -> int | None:
        """SIGKILL, as a crash or a power cut: no clean-up in the child (its token is dropped
        when its links close). Waits for the exit; returns the exit code."""
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.p.wait(timeout_s)
        return self.p.returncode

    def freeze(self) -> None:
        """SIGSTOP: the process stops mid-flight (a hung robot); its links stay open but go
        silent, so the others' leases expire. :meth:`thaw` resumes it."""
        if self.p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGSTOP)

    def thaw(self) -> None:
        """SIGCONT after :meth:`freeze`."""
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.pid, signal.SIGCONT)

    def stop(self, grace_s: float = 5.0, kill_wait_s: float = 30.0) -> int | None:
        """SIGINT, then SIGKILL after ``grace_s``; returns the exit code. A child that is not
        gone ``kill_wait_s`` after SIGKILL (a saturated or swapping host) is logged and its
        code is None: stopping never raises, so a caller's clean-up goes on."""
        if self.p.poll() is None:
            self.interrupt()
            try:
                self.p.wait(grace_s)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(self.pid, signal.SIGKILL)
                try:
                    self.p.wait(kill_wait_s)
                except subprocess.TimeoutExpired:
                    log.error("%s (pid %d) did not exit %g s after SIGKILL", self.name,
                              self.pid, kill_wait_s)
        self.reader.join(2)
        with contextlib.suppress(Exception):
            self._err.close()
        return self.p.returncode

    def stderr_tail(self, n: int = 2000) -> str:
        try:
            return self.err_path.read_text(errors="replace")[-n:]
        except OSError:
            return ""


@dataclass
class SwarmSpec:
    robots: int = 4
    humans: int = 1
    scenario: int = 3
    seconds: float = 30.0
    drop: float = 0.3
    seed: int = 0
    port: int = 7447
    fleet: str = "default"
    weights: str | None = None
    peer_args: list[str] = field(default_factory=list)
    sim_args: list[str] = field(default_factory=list)
    # A fleet folder (swarm fleet init): every process joins as its member, over mutual TLS.
    secure: str | None = None
    # The robot peers run this much nicer than the sim: the sim is the cameras' clock, and a
    # real camera does not slow down because its robot is busy. With equal priorities a
    # fleet that saturates the host slowed the sim itself (16 robots on 2 cores: 3-8 Hz
    # instead of 10), so every figure of the run was at a rate nobody asked for; at nice 5
    # the sim still fell to 8 Hz there, at 10 it kept 10 Hz. Only matters when the host is
    # saturated: the robots then fall behind (`late`), not the cameras.
    peer_nice: int = 10

    @property
    def robot_ids(self) -> list[str]:
        return [f"r{i + 1}" for i in range(self.robots)]

    @property
    def scheme(self) -> str:
        return "tls" if self.secure else "tcp"

    @property
    def hub(self) -> str:
        return loop_endpoint(self.port, self.scheme)

    def endpoint(self, port: int = 0) -> str:
        return loop_endpoint(port, self.scheme)

    def secure_args(self) -> list[str]:
        return ["--secure", self.secure] if self.secure else []


def _swarm_cmd() -> list[str]:
    return [sys.executable, "-m", "swarm_cli.main"]


def _zenoh_flags(listen: str, connect: str | None) -> list[str]:
    out = ["--no-multicast-scouting", "--listen", listen]
    if connect:
        out += ["--connect", connect]
    return out


class LocalSwarm:
    def __init__(self, spec: SwarmSpec, on_event: Callable[[str, dict], None] | None = None,
                 log_dir: Path | None = None) -> None:
        self.spec = spec
        self.on_event = on_event
        self.log_dir = Path(log_dir or tempfile.mkdtemp(prefix="swarm-demo-"))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.peers: dict[str, Child] = {}
        self.retired: list[Child] = []  # peers killed and restarted (restart_peer)
        self.sim: Child | None = None
        self.env = child_env()

    def peer_argv(self, robot: str) -> list[str]:
        s = self.spec
        argv = [*_swarm_cmd(), "peer", "--robot", robot, "--fleet", s.fleet, "--drop",
                str(s.drop), "--seed", str(s.seed), "--log-json", "--summary-every", "0"]
        if s.weights:
            argv += ["--weights", s.weights]
        hub_listener = robot == s.robot_ids[0]
        argv += _zenoh_flags(s.hub if hub_listener else s.endpoint(0),
                             None if hub_listener else s.hub)
        return argv + s.secure_args() + list(s.peer_args)

    def sim_argv(self) -> list[str]:
        s = self.spec
        return [*_swarm_cmd(), "sim", "--fleet", s.fleet, "--scenario", str(s.scenario),
                "--robots", str(s.robots), "--humans", str(s.humans), "--seconds",
                str(s.seconds), "--seed", str(s.seed), "--wait-robots", str(s.robots),
                "--wait-s", "60", *_zenoh_flags(s.endpoint(0), s.hub), *s.secure_args(),
                *s.sim_args]

    def start_peer(self, robot: str, log_name: str | None = None) -> Child:
        """Start ``robot``'s peer; ``log_name`` (default the robot id) names its stderr file
        and is the name ``on_event`` gets."""
        c = Child(log_name or robot, self.peer_argv(robot), self.on_event, self.log_dir,
                  self.env, nice=self.spec.peer_nice)
        self.peers[robot] = c
        return c

    def restart_peer(self, robot: str) -> Child:
        """SIGKILL ``robot``'s peer and start it again at once (``<robot>.<n>`` logs); the
        killed process stays in :attr:`retired` with its events."""
        old = self.peers[robot]
        old.kill()
        old.stop()  # reaps it, joins its reader, closes its log
        self.retired.append(old)
        n = sum(1 for c in self.retired if c.argv == old.argv)
        return self.start_peer(robot, f"{robot}.{n}")

    def children(self) -> list[Child]:
        """Every process started, the retired ones included, the sim last."""
        return [*self.retired, *self.peers.values(), *([self.sim] if self.sim else [])]

    def start_peers(self, timeout: float = 120.0) -> list[str]:
        """Start every peer (the hub first); returns the robots that failed to come up."""
        ids = self.spec.robot_ids
        hub = self.start_peer(ids[0])
        if hub.wait_event("start", timeout) is None:
            return ids
        for r in ids[1:]:
            self.start_peer(r)
        return [r for r in ids[1:] if self.peers[r].wait_event("start", timeout) is None]

    def start_sim(self) -> Child:
        self.sim = Child("sim", self.sim_argv(), None, self.log_dir, self.env)
        return self.sim

    def wait_sim(self, timeout: float) -> int | None:
        if self.sim is None:
            return None
        try:
            return self.sim.p.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def memory_mib(self) -> dict[str, dict[str, float]]:
        """``rss_mib`` / ``pss_mib`` and ``cpu_s`` (CPU seconds so far) of every live child
        (peers by robot id, and ``sim``)."""
        kids = {**self.peers, **({"sim": self.sim} if self.sim is not None else {})}
        out = {}
        for name, c in kids.items():
            m = proc_memory_mib(c.pid) if c.alive() else None
            if m is not None:
                out[name] = {**m, "cpu_s": proc_cpu_s(c.pid)}
        return out

    def stop(self) -> dict[str, int | None]:
        codes: dict[str, int | None] = {}
        if self.sim is not None:
            codes["sim"] = self.sim.stop()
        for c in self.peers.values():
            c.interrupt()
        for r, c in self.peers.items():
            codes[r] = c.stop()
        return codes
