"""Network benchmarks of ``swarm bench``: codec cost, frame-to-decision latency, raw Zenoh RTT.

* ``codec_us``: encode / decode of the messages a robot handles per frame (embedding, vote,
  decision, and its camera frame), microseconds;
* ``e2e_ms``: ``--robots`` peers (4) and the sim with ``--humans`` workers (1) on loopback, no
  loss: time from a frame's publication by the sim (the FrameMsg's ``ts``) to each robot's
  published decision for it;
* ``zenoh_rtt_ms``: in the same run, at the same 10 Hz pace, a ping from this process to a
  bare Zenoh echo process and back: what the network itself costs (one way is about half);
* ``peer_cpu_ms``: in the same run, the peers' CPU per robot-frame by thread (their loop,
  zenoh-python's callback threads, Zenoh's receiving, sending and other pools;
  peer/thread_cpu.py), from 1 s after the first decision to 1.5 s before the frames end,
  over the robot-frames of the frame clock in between;
* ``e2e_tls_ms`` (``swarm bench --secure``): ``e2e_ms`` again with every process a member of a
  throwaway fleet over mutual TLS with access control, right after the plain run, and
  ``tls_overhead``: the ratio of the two (docs/security.md).

``python -m peer.bench_net echo --connect ENDPOINT`` is the echo process.
"""

from __future__ import annotations

import argparse
import json
import queue
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from peer.stop_request import StopRequest
from peer.thread_cpu import per_robot_frame_ms, thread_cpu_s

PING_KEY = "swarm/{fleet}/bench/ping"
PONG_KEY = "swarm/{fleet}/bench/pong"
# The sim's frame clock in the network runs unless --net-rate says otherwise (Hz).
FRAME_RATE_HZ = 10.0


def _stats(xs: list[float], scale: float = 1.0) -> dict[str, float | int | None]:
    if not xs:
        return {"p50": None, "p99": None, "n": 0}
    a = np.asarray(xs, dtype=np.float64) * scale
    return {"p50": round(float(np.percentile(a, 50)), 3),
            "p99": round(float(np.percentile(a, 99)), 3), "n": len(xs)}


def measure_codec(args: argparse.Namespace) -> dict[str, Any]:
    from codec import (
        DecisionMsg,
        EmbeddingMsg,
        FrameMsg,
        VoteMsg,
        decode,
        encode,
    )

    rng = np.random.default_rng(0)
    iters = max(100, min(int(getattr(args, "iters", 1000)), 5000))
    m = 12
    msgs = {
        "embedding": EmbeddingMsg(robot="r1", human=1, frame=1, ts=time.time(),
                                  emb=rng.standard_normal(128).astype(np.float32), vis=0.5),
        "vote": VoteMsg(robot="r1", human=1, frame=1, ts=time.time(), pred=2, conf=0.7, vis=0.5,
                        mode="collective-4",
                        probs=np.array([0.1, 0.1, 0.7, 0.1], np.float32)),
        "decision": DecisionMsg(robot="r1", human=1, frame=1, ts=time.time(),
                                frame_ts=time.time(), pred=2,
                                mode="collective-4", n=4, voters=("r1", "r2", "r3", "r4"),
                                weights=np.array([0.0, 0.1, 0.8, 0.1], np.float32)),
        "frame": FrameMsg(robot="r1", frame=1, ts=time.time(), t=0.1,
                          pose=np.zeros(3, np.float32),
                          cam=np.array([600, 600, 320, 240, 640, 480, 1.0, 12.0], np.float32),
                          cls=np.array([0] + [4] * (m - 1), np.int64),
                          box=np.tile(np.array([10, 10, 50, 90], np.float32), (m, 1)),
                          conf=np.full(m, 0.9, np.float32),
                          track=np.array([1] + [-1] * (m - 1), np.int64),
                          color=np.full((m, 3), 0.5, np.float32),
                          kp={0: np.full((17, 3), 0.5, np.float32)}, vis=0.5),
    }
    enc: dict[str, list[float]] = {}
    dec: dict[str, list[float]] = {}
    for kind, msg in msgs.items():
        payload = encode(msg)
        e, d = [], []
        for _ in range(iters):
            t = time.perf_counter()
            payload = encode(msg)
            t1 = time.perf_counter()
            decode(kind, payload)
            t2 = time.perf_counter()
            e.append(t1 - t)
            d.append(t2 - t1)
        enc[kind], dec[kind] = e, d
    hot = ("embedding", "vote", "decision")
    return {
        "encode": _stats([x for k in hot for x in enc[k]], 1e6),
        "decode": _stats([x for k in hot for x in dec[k]], 1e6),
        "by_kind": {k: {"encode": _stats(enc[k], 1e6), "decode": _stats(dec[k], 1e6),
                        "bytes": len(encode(msgs[k]))} for k in msgs},
    }


def _open(connect: str, listen: str) -> Any:
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(False))
    conf.insert_json5("listen/endpoints", json.dumps([listen]))
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    return zenoh.open(conf)


def echo_main(argv: list[str]) -> int:
    """The echo process: every ping comes back on the pong key, untouched."""
    import signal

    p = argparse.ArgumentParser(prog="python -m peer.bench_net echo")
    p.add_argument("--connect", required=True)
    p.add_argument("--fleet", default="default")
    a = p.parse_args(argv)
    q: queue.SimpleQueue = queue.SimpleQueue()
    stop = StopRequest()
    stop.wake_with(lambda: q.put(None))  # the get below (peer/stop_request.py says why)
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    session = _open(a.connect, "tcp/127.0.0.1:0")
    try:
        pub = session.declare_publisher(PONG_KEY.format(fleet=a.fleet), express=True)
        sub = session.declare_subscriber(PING_KEY.format(fleet=a.fleet),
                                         lambda s: q.put(s.payload.to_bytes()))
        print(json.dumps({"event": "start"}), flush=True)
        while not stop.is_set():
            try:
                b = q.get(timeout=0.1)
            except queue.Empty:
                continue
            if b is not None:
                pub.put(b)
        sub.undeclare()
        pub.undeclare()
    finally:
        session.close()
    return 0


def measure_network(args: argparse.Namespace, secure: str | None = None) -> dict[str, Any]:
    """One loopback run: 4 peers + sim (+ echo when plain); returns e2e_ms and zenoh_rtt_ms.
    ``secure``: a fleet folder; every process joins as its member over TLS (no echo: the
    fleet's access control has no bench keys)."""
    from peer.launch import Child, LocalSwarm, SwarmSpec, free_port, loop_endpoint, port_free

    robots = int(getattr(args, "robots", 4) or 4)
    seconds = float(getattr(args, "net_seconds", 15.0) or 15.0)
    port = int(getattr(args, "net_port", 0) or 0)
    if not port:
        port = free_port()
    if not port_free(port):
        raise RuntimeError(f"port {port} in use")
    humans = int(getattr(args, "humans", 1) or 1)
    rate = float(getattr(args, "net_rate", FRAME_RATE_HZ) or FRAME_RATE_HZ)
    spec = SwarmSpec(robots=robots, humans=humans, scenario=int(getattr(args, "net_scenario", 3)),
                     seconds=seconds, drop=0.0, seed=int(getattr(args, "seed", 0)), port=port,
                     weights=getattr(args, "weights", None), secure=secure,
                     sim_args=["--rate", f"{rate:g}"])
    swarm = LocalSwarm(spec)
    echo = None
    session = None
    rtts: list[float] = []
    warm_frames = 10  # the first second: peers learning the delivery times
    try:
        failed = swarm.start_peers()
        if failed:
            raise RuntimeError(f"peers {failed} did not start: "
                               f"{swarm.peers[failed[0]].stderr_tail()}")
        if secure:
            return _secure_run(swarm, spec, seconds, warm_frames)
        echo = Child("echo", [sys.executable, "-m", "peer.bench_net", "echo", "--connect",
                              spec.hub], None, swarm.log_dir, swarm.env)
        if echo.wait_event("start", 60) is None:
            raise RuntimeError(f"echo did not start: {echo.stderr_tail()}")
        session = _open(spec.hub, loop_endpoint(0))
        pongs: queue.SimpleQueue = queue.SimpleQueue()
        sub = session.declare_subscriber(
            PONG_KEY.format(fleet=spec.fleet),
            lambda s: pongs.put((time.perf_counter(), s.payload.to_bytes()[:8])))
        ping = session.declare_publisher(PING_KEY.format(fleet=spec.fleet), express=True)
        time.sleep(0.5)
        swarm.start_sim()
        body = bytes(592)  # with the 8-byte sequence number: about an embedding message
        t0 = time.monotonic()
        k = 0
        # The CPU window runs from 1 s after the first decision to 1.5 s before the frames end.
        cpu = _CpuWindow(swarm, start_s=1.0, end_s=max(2.0, seconds - 1.5))
        t_frames = None
        while swarm.sim is not None and swarm.sim.alive() and time.monotonic() - t0 < seconds + 90:
            if t_frames is None and _decided(swarm):
                t_frames = time.monotonic()
            if t_frames is not None:
                cpu.tick(time.monotonic() - t_frames)
            # Half a period off the frames' phase would be kinder; same pace is what we want.
            t_next = t0 + k * 0.1
            time.sleep(max(0.0, t_next - time.monotonic()))
            seq = k.to_bytes(8, "little")
            t = time.perf_counter()
            ping.put(seq + body)
            rtt = _await_pong(pongs, seq, t, 0.09)
            if rtt is not None:
                rtts.append(rtt)
            k += 1
        sub.undeclare()
        ping.undeclare()
        time.sleep(0.3)
    finally:
        swarm.stop()
        if echo is not None:
            echo.stop()
        if session is not None:
            session.close()
    return {"e2e_ms": _e2e(swarm, spec, seconds, warm_frames),
            "zenoh_rtt_ms": _stats(rtts[warm_frames:], 1000.0),
            "peer_cpu_ms": cpu.result(spec.robots, rate)}


def _decided(swarm: Any) -> bool:
    """Some peer has decided a frame: the sim's frames have begun."""
    return any(e.get("event") == "decision" for c in swarm.peers.values()
               for e in list(c.events))


class _CpuWindow:
    """The peers' thread CPU sampled when the run passes ``start_s`` and ``end_s`` (s since
    the first decision)."""

    def __init__(self, swarm: Any, start_s: float, end_s: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.swarm, self.start_s, self.end_s, self.clock = swarm, start_s, end_s, clock
        self.samples: list[tuple[float, dict[int, dict[str, float]]]] = []

    def tick(self, t: float) -> None:
        due = (self.start_s, self.end_s)
        if len(self.samples) < 2 and t >= due[len(self.samples)]:
            self.samples.append((self.clock(), self._sample()))

    def _sample(self) -> dict[int, dict[str, float]]:
        out = {}
        for c in self.swarm.peers.values():
            cpu = thread_cpu_s(c.pid) if c.alive() else None
            if cpu is not None:
                out[c.pid] = cpu
        return out

    def result(self, robots: int, rate_hz: float) -> dict[str, Any]:
        if len(self.samples) < 2:
            return {"per_robot_frame": None, "window_s": None, "robots": robots}
        (t_a, a), (t_b, b) = self.samples
        window = t_b - t_a
        per = per_robot_frame_ms(a, b, robots * window * rate_hz)
        return {"per_robot_frame": per, "window_s": round(window, 2), "robots": robots,
                "rate_hz": rate_hz,
                "cores": round(per["total"] * robots * rate_hz / 1000.0, 2) if per else None}


def _e2e(swarm: Any, spec: Any, seconds: float, warm_frames: int) -> dict[str, Any]:
    lat = []
    for c in swarm.peers.values():
        for e in c.events:
            if (e.get("event") == "decision" and e.get("latency_ms") is not None
                    and int(e["frame"]) >= warm_frames):
                lat.append(float(e["latency_ms"]))
    return {**_stats(lat), "robots": spec.robots, "humans": spec.humans,
            "scenario": spec.scenario,
            "seconds": seconds, "transport": spec.scheme}


def _secure_run(swarm: Any, spec: Any, seconds: float, warm_frames: int) -> dict[str, Any]:
    """The sim and the peers only (the caller's ``finally`` stops them)."""
    swarm.start_sim()
    swarm.wait_sim(seconds + 90)
    time.sleep(0.3)  # the last frame's decisions
    swarm.stop()
    return {"e2e_ms": _e2e(swarm, spec, seconds, warm_frames)}


def _await_pong(pongs: queue.SimpleQueue, seq: bytes, t_sent: float,
                timeout_s: float) -> float | None:
    """Round trip of the ping numbered ``seq``, None if it is not back within the timeout.
    A pong of an earlier ping (it came back after its own timeout) is skipped, never paired
    with this one."""
    end = t_sent + timeout_s
    while True:
        left = end - time.perf_counter()
        if left <= 0:
            return None
        try:
            t_got, tag = pongs.get(timeout=left)
        except queue.Empty:
            return None
        if tag == seq:
            return t_got - t_sent


_NET_CACHE: dict[int, dict[str, Any]] = {}


def _network_once(args: argparse.Namespace) -> dict[str, Any]:
    key = id(args)
    if key not in _NET_CACHE:
        _NET_CACHE[key] = measure_network(args)
    return _NET_CACHE[key]


_TLS_CACHE: dict[int, dict[str, Any]] = {}


def _tls_once(args: argparse.Namespace) -> dict[str, Any]:
    """The same run over mutual TLS, in a throwaway fleet (deleted afterwards)."""
    import shutil

    from peer.fleet.runtime import throwaway_fleet

    key = id(args)
    if key not in _TLS_CACHE:
        robots = int(getattr(args, "robots", 4) or 4)
        root = throwaway_fleet([f"r{i + 1}" for i in range(robots)])
        try:
            _TLS_CACHE[key] = measure_network(args, secure=str(root))
        finally:
            shutil.rmtree(root, ignore_errors=True)
    return _TLS_CACHE[key]


def tls_overhead(args: argparse.Namespace) -> dict[str, Any]:
    """Frame-to-decision latency over TLS divided by plain tcp, from the two runs."""
    plain, tls = _network_once(args)["e2e_ms"], _tls_once(args)["e2e_ms"]
    out: dict[str, Any] = {"tcp_ms": {k: plain[k] for k in ("p50", "p99", "n")},
                           "tls_ms": {k: tls[k] for k in ("p50", "p99", "n")}}
    for q in ("p50", "p99"):
        out[f"ratio_{q}"] = (round(tls[q] / plain[q], 3) if tls[q] and plain[q] else None)
    return out


# For swarm_cli/cmd_bench.py: name -> fn(args) -> dict; e2e_ms and zenoh_rtt_ms share one run.
MEASUREMENTS = {
    "codec_us": measure_codec,
    "e2e_ms": lambda args: _network_once(args)["e2e_ms"],
    "zenoh_rtt_ms": lambda args: _network_once(args)["zenoh_rtt_ms"],
    "peer_cpu_ms": lambda args: _network_once(args)["peer_cpu_ms"],
    "e2e_tls_ms": lambda args: _tls_once(args)["e2e_ms"],
    "tls_overhead": tls_overhead,
}
# Run only with swarm bench --secure (each is a second network run).
SECURE_ONLY = ("e2e_tls_ms", "tls_overhead")
SECURE_DEFAULT = ("e2e_ms", "e2e_tls_ms", "tls_overhead")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "echo":
        sys.exit(echo_main(sys.argv[2:]))
    print("usage: python -m peer.bench_net echo --connect ENDPOINT", file=sys.stderr)
    sys.exit(2)
