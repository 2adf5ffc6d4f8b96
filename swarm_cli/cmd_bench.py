"""``swarm bench``: how long a robot's work takes, as JSON-friendly numbers.

Measurements are functions in :data:`MEASUREMENTS` (name -> fn(args) -> dict); each becomes a
top-level key of the JSON. ``frame_compute_us`` is the per-frame compute of one robot for one
human (graph, GCN, GRU over the window, consensus). Other modules add theirs by appending to
:data:`MEASUREMENTS` (or with ``--only``, pick some).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from swarm.tracking.naming import NAMINGS
from swarm_cli.errors import usage_error

log = logging.getLogger("swarm.bench")


def _observations(robots: int, seed: int) -> tuple[list[Any], int, str]:
    """Frames of one robot that see one human: from the simulator if present, else synthetic."""
    from swarm.bench import synthetic_observations

    try:
        from sim_bridge.dataset import generate_episodes
        from sim_bridge.episodes import EpisodeSpec
    except ImportError:
        return synthetic_observations(), 1, "synthetic"
    spec = EpisodeSpec(scenario=3, robots=robots, humans=1, seconds=30.0)
    ep = generate_episodes(spec, 1, seed=seed, workers=1)[0]
    seen = ep.human_seen()[:, :, 0]
    r = int(seen.sum(axis=1).argmax())
    obs = [ep.observation(r, f) for f in range(seen.shape[1]) if seen[r, f]][:200]
    return obs, ep.humans[0], "sim_bridge scenario 3"


def measure_frame_compute(args: argparse.Namespace) -> dict[str, Any]:
    import torch

    from swarm.bench import frame_compute
    from swarm.bundle import ModelBank

    torch.set_num_threads(args.threads)
    bank = ModelBank.load(args.weights)
    obs, human, source = _observations(args.robots, args.seed)
    res = frame_compute(bank, obs, human, iters=args.iters, robots=args.robots)
    res["source"] = source
    return res


def measure_camera(args: argparse.Namespace) -> dict[str, Any]:
    """Render + pixel detection per robot-frame (p50/p99 at the top level, the two stages
    under ``stages``) and whether ``--robots`` robots at 10 Hz keep up (docs/camera.md)."""
    from sim_bridge.bench_render import bench_render

    r = bench_render(frames=args.camera_frames, robots=args.robots, seed=args.seed)
    return {"p50": r["total_us"]["p50"], "p99": r["total_us"]["p99"],
            "stages": {"render": r["render_us"], "pixel_detect": r["pixel_detect_us"],
                       f"tick_{args.robots}_robots": r["tick_us"]},
            **{k: r[k] for k in ("robot_frames", "robots", "image_px", "tick_budget_us",
                                 "tick_keeps_up_p50", "tick_keeps_up_p99")}}


def _tracking(args: argparse.Namespace, robots: int) -> dict[str, Any]:
    from sim_bridge.episodes import EpisodeSpec
    from swarm.bench import tracking_compute

    world = EpisodeSpec(scenario=3, robots=robots, humans=3, seconds=30.0).world()
    wf = world.reset(seed=args.seed)
    frames = [wf.observations]
    for _ in range(args.tracking_frames - 1):
        frames.append(world.step().observations)
    res = tracking_compute(frames, naming=args.naming)
    res["source"] = "sim_bridge scenario 3, 3 workers, anonymous ids, pose noise 0.1 m / 2 deg"
    return res


def measure_tracking(args: argparse.Namespace) -> dict[str, Any]:
    """Tracking + fleet ids per robot-frame: scenario 3, --robots robots, 3 workers, anonymous
    frames with the default pose noise (docs/association.md)."""
    return _tracking(args, args.robots)


def measure_tracking16(args: argparse.Namespace) -> dict[str, Any]:
    """The same with 16 robots, whatever --robots says: each robot associates against the
    reports of 15 others (the fleet of ``swarm demo --robots 16``)."""
    return _tracking(args, 16)


def measure_onnx(args: argparse.Namespace) -> dict[str, Any]:
    """The ONNX detector per camera image: letterbox, model, decode + NMS (docs/detectors.md);
    on a generated 640-input model unless --onnx-model names a real export."""
    from sim_bridge.yolo.bench import bench_onnx

    return bench_onnx(args.onnx_model, args.onnx_classes, frames=args.onnx_frames,
                      seed=args.seed, threads=args.threads)


def measure_sim_tick(args: argparse.Namespace) -> dict[str, Any]:
    """The sim bridge's CPU per 10 Hz tick: --robots robots, --humans workers, scenario 3,
    default detector, ids and pose noise; everything but Zenoh's sending (docs/deploy.md)."""
    from sim_bridge.bench_tick import bench_tick

    return bench_tick(frames=args.sim_frames, robots=args.robots, humans=args.humans,
                      seed=args.seed)


# Name -> measurement. Keys of the JSON; extend with more functions of the same signature.
MEASUREMENTS: dict[str, Callable[[argparse.Namespace], dict[str, Any]]] = {
    "frame_compute_us": measure_frame_compute,
    "camera_us": measure_camera,
    "tracking_us": measure_tracking,
    "tracking16_us": measure_tracking16,
    "onnx_detect_us": measure_onnx,
    "sim_tick_us": measure_sim_tick,
}

# The network part (codec_us, e2e_ms, zenoh_rtt_ms) lives in peer/bench_net.py.
try:
    from peer.bench_net import MEASUREMENTS as _NETWORK_MEASUREMENTS
    from peer.bench_net import SECURE_DEFAULT, SECURE_ONLY
except ImportError:  # pragma: no cover - a build without the peer package
    _NETWORK_MEASUREMENTS = {}
    SECURE_DEFAULT = SECURE_ONLY = ()
MEASUREMENTS.update(_NETWORK_MEASUREMENTS)
try:  # peer start to its liveliness token (peer/bench_start.py)
    from peer.bench_start import MEASUREMENTS as _START_MEASUREMENTS
except ImportError:  # pragma: no cover - a build without the peer package
    _START_MEASUREMENTS = {}
MEASUREMENTS.update(_START_MEASUREMENTS)
# The ROS 2 input's cost per frame (peer/bench_ros2.py, docs/ros2.md).
try:
    from peer.bench_ros2 import MEASUREMENTS as _ROS2_MEASUREMENTS
except ImportError:  # pragma: no cover - a build without the peer package
    _ROS2_MEASUREMENTS = {}
MEASUREMENTS.update(_ROS2_MEASUREMENTS)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("bench", help="time a robot's per-frame work",
                              description="Micro-benchmarks; p50/p99 in microseconds.")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write results here")
    p.add_argument("--weights", default=None, help="model bank (default: packaged)")
    p.add_argument("--iters", type=int, default=1000, help="timed repetitions per step")
    p.add_argument("--robots", type=int, default=4, help="robots in the swarm")
    p.add_argument("--humans", type=int, default=1,
                   help="workers in the network run (e2e_ms, zenoh_rtt_ms)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (a peer uses 1)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--camera-frames", type=int, default=40,
                   help="camera_us: world frames rendered and detected (x --robots)")
    p.add_argument("--tracking-frames", type=int, default=300,
                   help="tracking_us, tracking16_us: world frames replayed (x --robots, x 16 "
                        "robot-frames)")
    p.add_argument("--naming", choices=NAMINGS, default=NAMINGS[0],
                   help="tracking_us, tracking16_us: how the robots name workers fleet-wide")
    p.add_argument("--onnx-model", default=None, metavar="MODEL.onnx",
                   help="onnx_detect_us: time this YOLO export (default: a generated one)")
    p.add_argument("--onnx-classes", default=None, metavar="CLASSES.json",
                   help="onnx_detect_us: its class map (docs/detectors.md)")
    p.add_argument("--onnx-frames", type=int, default=20,
                   help="onnx_detect_us: world frames rendered and detected (x 2 robots)")
    p.add_argument("--sim-frames", type=int, default=100,
                   help="sim_tick_us: sim bridge ticks timed (--robots robots, --humans workers)")
    p.add_argument("--ros2-frames", type=int, default=30,
                   help="ros2_input_us: frames of a one-robot pixel world fed to the input")
    p.add_argument("--net-rate", type=float, default=10.0, metavar="HZ",
                   help="frame clock of the network runs (e2e_ms, peer_cpu_ms), at most 10; "
                        "a fleet that saturates the host at 10 Hz shows its cost per frame "
                        "unsaturated at a lower one")
    p.add_argument("--secure", action="store_true",
                   help="frame-to-decision latency over plain tcp and over mutual TLS with "
                        f"access control in the same run ({', '.join(SECURE_DEFAULT)}; a "
                        "throwaway fleet)")
    p.add_argument("--only", nargs="*", default=None, metavar="NAME",
                   help=f"run only these measurements ({', '.join(MEASUREMENTS)})")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not 0.0 < args.net_rate <= 10.0:
        return usage_error("bench", f"--net-rate must be within (0, 10] Hz, got {args.net_rate}")
    if args.only:
        names = list(args.only)
    elif args.secure:
        names = list(SECURE_DEFAULT)
    else:
        names = [n for n in MEASUREMENTS if n not in SECURE_ONLY]
    unknown = [n for n in names if n not in MEASUREMENTS]
    if unknown:
        print(f"unknown measurement(s): {', '.join(unknown)}", file=sys.stderr)
        return 2
    results: dict[str, Any] = {}
    for name in names:
        results[name] = MEASUREMENTS[name](args)
    # Each measurement's unit is the end of its name (_us, _ms).
    print("| measurement | p50 | p99 |")
    print("|---|---|---|")
    for name, r in results.items():
        if not isinstance(r, dict):
            continue
        d = 1 if name.endswith("_ms") else 0
        rows = [(name, r)] if "p50" in r else []
        rows += [(f"{name}.{stage}", st) for stage, st in r.get("stages", {}).items()]
        # codec_us: encode and decode of the hot kinds, then each kind's.
        rows += [(f"{name}.{part}", r[part]) for part in ("encode", "decode")
                 if isinstance(r.get(part), dict) and "p50" in r[part]]
        for label, st in rows:
            print(f"| {label} | {st['p50']:.{d}f} | {st['p99']:.{d}f} |")
    tls = results.get("tls_overhead")
    if isinstance(tls, dict):
        print(f"\nframe to decision, plain tcp p50 {tls['tcp_ms']['p50']} ms / p99 "
              f"{tls['tcp_ms']['p99']} ms; mutual TLS p50 {tls['tls_ms']['p50']} ms / p99 "
              f"{tls['tls_ms']['p99']} ms: ratio p50 {tls['ratio_p50']}, p99 "
              f"{tls['ratio_p99']}")
    onnx = results.get("onnx_detect_us")
    if isinstance(onnx, dict) and "p50" in onnx:
        print(f"\nonnx detector ({onnx['model']}, {onnx['task']}, input "
              f"{onnx['input_px'][1]}x{onnx['input_px'][0]}, {onnx['image_px'][0]}x"
              f"{onnx['image_px'][1]} images, {onnx['threads']} thread(s)): p50 "
              f"{onnx['p50'] / 1e3:.1f} ms, p99 {onnx['p99'] / 1e3:.1f} ms per image")
    cpu = results.get("peer_cpu_ms")
    if isinstance(cpu, dict) and cpu.get("per_robot_frame"):
        per = cpu["per_robot_frame"]
        parts = ", ".join(f"{k} {per[k]:.1f}" for k in per if k != "total")
        print(f"\npeers' CPU per robot-frame ({cpu['robots']} robots, {cpu['window_s']} s at "
              f"{cpu['rate_hz']:g} Hz): {per['total']:.1f} ms ({parts}), {cpu['cores']} cores")
    sim = results.get("sim_tick_us")
    if isinstance(sim, dict) and "p50" in sim:
        print(f"\nsim bridge: {sim['robots']} robots, {sim['humans']} workers: CPU per tick p50 "
              f"{sim['p50'] / 1e3:.1f} ms, p99 {sim['p99'] / 1e3:.1f} ms, mean "
              f"{sim['mean'] / 1e3:.1f} ms of the {sim['tick_budget_us'] / 1e3:.0f} ms tick")
    cam = results.get("camera_us")
    if isinstance(cam, dict) and "tick_budget_us" in cam:
        tick = cam["stages"][f"tick_{cam['robots']}_robots"]
        verdict = "keeps up" if cam["tick_keeps_up_p99"] else (
            "keeps up at p50 only" if cam["tick_keeps_up_p50"] else "does NOT keep up")
        print(f"\ncamera path: {cam['robots']} robots x render + pixel detection per 10 Hz "
              f"tick p50 {tick['p50'] / 1e3:.1f} ms, p99 {tick['p99'] / 1e3:.1f} ms of "
              f"{cam['tick_budget_us'] / 1e3:.0f} ms: {verdict}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
        log.info("wrote %s", args.json)
    return 0
