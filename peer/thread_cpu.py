"""Where a robot peer's CPU goes: its threads' CPU time from /proc, by what the threads are.

A peer process runs one loop thread (its main thread: the engine, decoding, the models),
the threads zenoh-python starts to run our callbacks (unnamed: they carry the process's
name), and Zenoh's own runtime pools, whose threads Zenoh names by pool: ``rx-N``
(receiving), ``tx-N`` (sending), ``net-N``, ``acc-N`` and ``app-N`` (links, accepting,
timers). ``swarm bench`` samples every peer twice during a run and divides the difference
by the robot-frames in between (peer/bench_net.py, ``peer_cpu_ms``).

Linux only; a process that is gone or a /proc without it gives ``None``.
"""

from __future__ import annotations

import os
from pathlib import Path

# In the order the bench prints them.
THREAD_CLASSES = ("loop", "callbacks", "zenoh_rx", "zenoh_tx", "zenoh_other")
_ZENOH_POOLS = {"rx": "zenoh_rx", "tx": "zenoh_tx", "net": "zenoh_other",
                "acc": "zenoh_other", "app": "zenoh_other"}


def thread_class(pid: int, tid: int, comm: str) -> str:
    """The class of thread ``tid`` of process ``pid`` whose name is ``comm``."""
    if tid == pid:
        return "loop"
    pool, _, index = comm.partition("-")
    if index.isdigit() and pool in _ZENOH_POOLS:
        return _ZENOH_POOLS[pool]
    return "callbacks"


def stat_cpu_s(path: Path) -> tuple[str, float] | None:
    """The name and the user + system CPU seconds of a process or thread from its /proc stat
    file (``/proc/PID/stat``, ``/proc/PID/task/TID/stat``); None when it is gone."""
    try:
        stat = path.read_text()
    except OSError:
        return None
    head, _, rest = stat.rpartition(")")  # "pid (comm": comm may hold spaces and parentheses
    fields = rest.split()  # after "pid (comm)": state is field 3
    return head.partition("(")[2], (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def thread_cpu_s(pid: int, proc: Path = Path("/proc")) -> dict[str, float] | None:
    """CPU seconds (user + system) so far of each thread class of process ``pid``."""
    out = dict.fromkeys(THREAD_CLASSES, 0.0)
    try:
        tids = [int(t) for t in os.listdir(proc / str(pid) / "task")]
    except (OSError, ValueError):
        return None
    for tid in tids:
        got = stat_cpu_s(proc / str(pid) / "task" / str(tid) / "stat")
        if got is None:
            continue  # the thread ended between the listing and the read
        comm, cpu_s = got
        out[thread_class(pid, tid, comm)] += cpu_s
    return out


def per_robot_frame_ms(before: dict[int, dict[str, float]], after: dict[int, dict[str, float]],
                       robot_frames: float) -> dict[str, float] | None:
    """Milliseconds of CPU per robot-frame by thread class (and ``total``), summed over the
    processes sampled in both; None without robot-frames or a common process."""
    pids = [p for p in after if p in before]
    if robot_frames <= 0 or not pids:
        return None
    out = {c: 1000.0 * sum(after[p][c] - before[p][c] for p in pids) / robot_frames
           for c in THREAD_CLASSES}
    out["total"] = sum(out.values())
    return {k: round(v, 2) for k, v in out.items()}
