"""Speed of the sim bridge's tick (``swarm bench --only sim_tick_us``): the CPU the sim spends
per 10 Hz frame, which a fleet on the same cores does not get.

It runs ``run_bridge`` itself (world step, detections, frame and truth messages, encoding) on
a session whose publishers only count bytes, so everything but Zenoh's own sending is timed,
tick by tick: CPU time of this process (``time.process_time``) and wall time.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from sim_bridge.bridge import BridgeConfig, run_bridge
from swarm.bench import percentiles_us

# Ticks before timing starts (the lookahead buffer is filled before the first one anyway).
WARMUP_TICKS = 5
TICK_BUDGET_US = 100_000.0


class _CountingPublisher:
    def __init__(self, sink: list[int]) -> None:
        self.sink = sink

    def put(self, payload: bytes) -> None:
        self.sink.append(len(payload))

    def undeclare(self) -> None:
        pass


class _CountingSession:
    """Enough of a Zenoh session for run_bridge: every put is counted, none is sent."""

    def __init__(self) -> None:
        self.sizes: list[int] = []

    def declare_publisher(self, key: str, express: bool = False) -> _CountingPublisher:
        return _CountingPublisher(self.sizes)


class _NoWait(threading.Event):
    """A stop event whose waits return at once: run_bridge's pacing and its final 0.3 s wait
    for the transmission queues have nothing to wait for here."""

    def wait(self, timeout: float | None = None) -> bool:
        return self.is_set()


def bench_tick(frames: int = 100, robots: int = 16, humans: int = 3, scenario: int = 3,
               seed: int = 0) -> dict[str, Any]:
    """Microseconds per tick of ``robots`` robots and ``humans`` workers (default detector,
    ids and pose noise): CPU (p50, p99, mean at the top level) and wall (``wall_us``)."""
    rate_hz = 1e6  # no pacing: tick after tick
    cfg = BridgeConfig(scenario=scenario, robots=robots, humans=humans, seed=seed,
                       seconds=(frames + WARMUP_TICKS) / rate_hz, rate_hz=rate_hz)
    cpu, wall = [], []

    def on_frame(_frame: int) -> None:
        cpu.append(time.process_time())
        wall.append(time.perf_counter())

    session = _CountingSession()
    ticks = run_bridge(session, cfg, _NoWait(), on_frame=on_frame)
    # Tick k's time: from the end of tick k - 1 to the end of tick k.
    cpu_s = np.diff(cpu)[WARMUP_TICKS - 1:].tolist()
    wall_s = np.diff(wall)[WARMUP_TICKS - 1:].tolist()
    return {**percentiles_us(cpu_s), "wall_us": percentiles_us(wall_s), "ticks": len(cpu_s),
            "robots": robots, "humans": humans, "scenario": scenario,
            "payload_bytes_per_tick": sum(session.sizes) / ticks,
            "tick_budget_us": TICK_BUDGET_US}
