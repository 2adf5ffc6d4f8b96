"""``swarm bench`` measurement ``peer_start_ms``: from ``swarm peer`` being started to its
liveliness token reaching another session.

This process opens a Zenoh session listening on loopback, then starts one peer at a time
connecting to it (a fresh interpreter each: imports, bank, session, the start probe) and
times Popen to the PUT of ``swarm/<fleet>/alive/<robot>``: the moment the fleet can count the
robot in. The peer is then stopped (SIGINT) before the next start.
"""

from __future__ import annotations

import argparse
import queue
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from codec.keys import alive_key
from peer.bench_net import _open, _stats
from peer.launch import Child, child_env, free_port, loop_endpoint

STARTS = 5


def measure_peer_start(args: argparse.Namespace) -> dict[str, Any]:
    import zenoh

    hub = loop_endpoint(free_port())
    session = _open(loop_endpoint(0), hub)
    puts: queue.SimpleQueue = queue.SimpleQueue()
    sub = session.liveliness().declare_subscriber(
        alive_key("default", "r1"),
        lambda smp: puts.put(time.perf_counter()) if smp.kind == zenoh.SampleKind.PUT else None)
    env = child_env()
    log_dir = Path(tempfile.mkdtemp(prefix="swarm-bench-start-"))
    times: list[float] = []
    failed = 0
    weights = ["--weights", args.weights] if getattr(args, "weights", None) else []
    try:
        for i in range(int(getattr(args, "starts", STARTS) or STARTS)):
            argv = [sys.executable, "-m", "swarm_cli.main", "peer", "--robot", "r1",
                    "--log-json", "--summary-every", "0", *weights, "--no-multicast-scouting",
                    "--listen", loop_endpoint(0), "--connect", hub]
            t0 = time.perf_counter()
            child = Child(f"start{i}", argv, None, log_dir, env)
            try:
                t = puts.get(timeout=60)
                times.append(t - t0)
            except queue.Empty:
                failed += 1
            finally:
                child.stop()
            time.sleep(0.3)  # the token's DELETE, before the next start
    finally:
        sub.undeclare()
        session.close()
    out = _stats(times, 1000.0)
    out.update({"max": round(max(times) * 1000.0, 1) if times else None, "failed": failed,
                "weights": Path(args.weights).name if getattr(args, "weights", None)
                else "default.npz"})
    return out


MEASUREMENTS = {"peer_start_ms": measure_peer_start}
