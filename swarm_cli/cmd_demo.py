"""``swarm demo``: a local swarm on loopback, mode switches live, a summary at the end.

Starts N robot peers and the sim bridge as separate processes on 127.0.0.1 (peer r1 listens on
``--port`` so that outside Zenoh tools can connect: ``z_sub -e tcp/127.0.0.1:7447 -k
'swarm/**'``), prints every mode change as it happens, scores the run against the sim's ground
truth (the demo subscribes to ``swarm/<fleet>/sim/truth`` itself) and prints a per-robot table.
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import signal
import sys
import threading
import time
from pathlib import Path

from swarm_cli.camera_args import CameraOptions, add_camera_args, camera_options
from swarm_cli.errors import check_output_dir, check_output_file, usage_error
from swarm_cli.world_args import WorldOptions, add_world_args, world_options

log = logging.getLogger("swarm.demo")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "demo", help="run 4 robot peers and the sim on loopback with packet loss",
        description="A local swarm: N peers + the sim bridge as separate processes on "
                    "127.0.0.1, Bernoulli loss on every robot, live mode switches, summary.")
    p.add_argument("--robots", type=int, default=4)
    p.add_argument("--humans", type=int, default=1)
    p.add_argument("--scenario", type=int, default=3, choices=[1, 2, 3])
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--rate", type=float, default=10.0, metavar="HZ",
                   help="frames per second, at most the contract's 10 (a slower clock for "
                        "a fleet larger than the machine carries at 10 Hz)")
    p.add_argument("--drop", type=float, default=0.3, help="loss probability per message")
    p.add_argument("--delay-ms", type=float, default=0.0, metavar="MS",
                   help="every robot holds the others' messages MS before handling them (an "
                        "emulated slow link; default 0)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the summary")
    p.add_argument("--port", type=int, default=7447, help="r1 listens on tcp/127.0.0.1:PORT")
    p.add_argument("--fleet", default="default")
    p.add_argument("--secure", nargs="?", const="", default=None, metavar="DIR",
                   help="mutual TLS and access control with the fleet in DIR (swarm fleet "
                        "init DIR --robots r1 ... rN); without DIR, a throwaway fleet in a "
                        "temporary folder. r1 then listens on tls/127.0.0.1:PORT")
    p.add_argument("--weights", default=None, help="model bank (default: packaged)")
    p.add_argument("--quiet", action="store_true", help="do not print mode changes")
    p.add_argument("--log-dir", type=Path, default=None, metavar="DIR",
                   help="write each peer's JSON event lines to DIR/<robot>.jsonl "
                        "(for swarm plot timeline)")
    p.add_argument("--peer-arg", action="append", default=[], metavar="ARG",
                   help="extra argument for every peer, e.g. --peer-arg=--deadline-ms=60")
    p.add_argument("--ros2", action="store_true",
                   help="the whole chain in ROS 2 form (docs/ros2.md): the sim publishes "
                        "rmw_zenoh topics, every peer reads them and publishes WorkerIntent")
    p.add_argument("--ros2-input", choices=("detections", "images"), default="detections",
                   help="with --ros2: the peers read the sim's detections, or its images and "
                        "detect themselves (implies --detector pixels)")
    # Passed on to the sim bridge (the detector also to every peer: it picks its bank).
    add_camera_args(p)
    # Anonymous by default: the peers track and name the workers themselves (--ids oracle
    # hands them the simulator's ids, and the peers then trust the frame's ids).
    add_world_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from peer.delay_line import check_delay_ms
    from peer.launch import port_free

    try:
        if args.ros2 and args.ros2_input == "images":
            args.detector = "pixels"  # the sim renders the images the peers detect in
        cam = camera_options(args)
        world = world_options(args)
    except ValueError as exc:
        print(f"swarm demo: {exc}", file=sys.stderr)
        return 2
    from sim_bridge.placement import MAX_ROBOTS  # the layout's six and the coverage search's

    if not 1 <= args.robots <= MAX_ROBOTS:
        print(f"swarm demo: --robots must be within 1..{MAX_ROBOTS} (the layout places six, "
              "the coverage search the rest)", file=sys.stderr)
        return 2
    if not 0.0 <= args.drop <= 1.0:
        print("swarm demo: --drop must be within [0, 1]", file=sys.stderr)
        return 2
    try:
        check_delay_ms(args.delay_ms)
    except ValueError as exc:
        return usage_error("demo", str(exc))
    if not args.seconds > 0:
        return usage_error("demo", f"--seconds must be > 0, got {args.seconds}")
    if not 0.0 < args.rate <= 10.0:
        # The peers' per-sender budgets (peer/budget.py) allow what 10 Hz implies.
        return usage_error("demo", f"--rate must be within (0, 10] Hz, got {args.rate}")
    if not 1 <= args.port <= 65535:
        return usage_error("demo", f"--port must be within 1..65535, got {args.port}")
    if args.weights is not None and not Path(args.weights).is_file():
        return usage_error("demo", f"--weights {args.weights}: no such file")
    # The outputs are checked (and their directories made) now: not after the whole run.
    try:
        if args.log_dir is not None:
            check_output_dir("--log-dir", args.log_dir)
        if args.json is not None:
            check_output_file("--json", args.json)
    except ValueError as exc:
        return usage_error("demo", str(exc))
    if not port_free(args.port):
        print(f"swarm demo: 127.0.0.1:{args.port} is in use; pick another --port",
              file=sys.stderr)
        return 2
    weights = args.weights
    if weights is None:
        from swarm.bundle import default_weights_path

        if not default_weights_path().exists():
            print(f"swarm demo: no model bank at {default_weights_path()} "
                  "(make weights, or pass --weights)", file=sys.stderr)
            return 2
    try:
        secure, throwaway = _secure_fleet(args)
    except ValueError as exc:
        print(f"swarm demo: {exc}", file=sys.stderr)
        return 2
    try:
        return _run(args, cam, weights, secure, world)
    finally:
        if throwaway:
            shutil.rmtree(secure, ignore_errors=True)


def _secure_fleet(args: argparse.Namespace) -> tuple[str | None, bool]:
    """The fleet folder to run with and whether it is a throwaway one; checks every member."""
    from peer.fleet.runtime import check_local_fleet, throwaway_fleet

    if args.secure is None:
        return None, False
    robots = [f"r{i + 1}" for i in range(args.robots)]
    if args.secure == "":
        root = throwaway_fleet(robots, args.fleet)
        print(f"throwaway fleet in {root}", flush=True)
        return str(root), True
    check_local_fleet(args.secure, robots)
    return str(Path(args.secure).resolve()), False


def _run(args: argparse.Namespace, cam: CameraOptions, weights: str | None,
         secure: str | None, world: WorldOptions) -> int:
    from peer.launch import LocalSwarm
    from peer.logs import format_mode_line
    from peer.scoring import sim_rate, summarize

    spec = swarm_spec(args, cam, weights, world)
    spec.secure = secure
    out_lock = threading.Lock()

    def on_event(name: str, ev: dict) -> None:
        if ev.get("event") == "mode" and not args.quiet:
            line = format_mode_line(ev["robot"], ev["human"], ev["frame"], ev["from"], ev["to"],
                                    ev.get("peers", []), ev.get("t"))
            with out_lock:
                print(line, flush=True)

    stop = threading.Event()

    def _stop(signum: int, _frame: object) -> None:
        stop.set()

    old_int = signal.signal(signal.SIGINT, _stop)
    old_term = signal.signal(signal.SIGTERM, _stop)
    swarm = LocalSwarm(spec, on_event)
    truth_raw: list[bytes] = []
    session = None
    memory: dict[str, dict[str, float]] = {}
    t_start = time.time()
    try:
        print(f"starting {spec.robots} peers (r1 on {spec.hub}) ...", flush=True)
        failed = swarm.start_peers()
        if failed:
            for r in failed:
                print(f"peer {r} did not start:\n{swarm.peers[r].stderr_tail()}",
                      file=sys.stderr)
            return 1
        session = _open_session(spec.hub, spec.endpoint(0), spec.secure)
        from codec import truth_key

        sub = session.declare_subscriber(truth_key(spec.fleet),
                                         lambda s: truth_raw.append(s.payload.to_bytes()))
        print(f"peers up in {time.time() - t_start:.1f} s; sim: scenario {spec.scenario}, "
              f"{spec.humans} human(s), {spec.seconds:g} s, drop {spec.drop}, "
              f"{f'messages {args.delay_ms:g} ms late, ' if args.delay_ms else ''}"
              f"detector {cam.detector}, ids {world.ids}, pose noise "
              f"{world.pose_noise_m:g} m / {world.pose_noise_deg:g} deg", flush=True)
        swarm.start_sim()
        deadline = time.monotonic() + spec.seconds + 90
        while not stop.is_set() and time.monotonic() < deadline:
            if swarm.wait_sim(0.2) is not None:
                break
        if swarm.sim is not None and swarm.sim.alive():
            print("stopping the sim early", file=sys.stderr)
        stop.wait(0.5)  # the last frame's decisions
        sub.undeclare()
        memory = swarm.memory_mib()  # before the peers stop: what they held at the end
    finally:
        codes = swarm.stop()
        if session is not None:
            session.close()
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)
    truth, views, stamps = decode_truths(truth_raw)
    events = {r: list(c.events) for r, c in swarm.peers.items()}
    if args.log_dir:
        write_peer_logs(args.log_dir, events)
    summary = summarize(spec.robot_ids, events, truth, views=views, drop=spec.drop,
                        seconds=spec.seconds,
                        extra={"scenario": spec.scenario, "humans": spec.humans,
                               "seed": spec.seed, "delay_ms": args.delay_ms,
                               "detector": cam.detector, "blur": cam.blur_kernel_px,
                               "noise": cam.noise_std_8bit,
                               "degrade_robots": list(cam.degrade_robots),
                               "ids": world.ids,
                               "pose_noise": [world.pose_noise_m, world.pose_noise_deg],
                               "same_clothes": world.same_clothes,
                               "ros2": args.ros2_input if args.ros2 else None,
                               "exit_codes": codes,
                               **sim_rate(stamps, args.rate),
                               **memory_summary(spec.robot_ids, memory),
                               "logs": str(swarm.log_dir)})
    return report(summary, args.json, codes, swarm.log_dir)


def decode_truths(raw: list[bytes]) -> tuple[dict[int, dict[int, int]],
                                              dict[int, dict[str, dict[int, int]]],
                                              dict[int, float]]:
    """The sim's truth messages (scoring only): frame -> worker -> label, frame -> robot ->
    detection row -> worker, and frame -> its truth's ts. Undecodable ones are skipped."""
    from codec import CodecError, decode_truth

    truth: dict[int, dict[int, int]] = {}
    views: dict[int, dict[str, dict[int, int]]] = {}
    stamps: dict[int, float] = {}
    for payload in list(raw):
        try:
            m = decode_truth(payload)
        except CodecError:
            continue
        truth[m.frame] = {h.human: h.label for h in m.humans}
        views[m.frame] = {v.robot: dict(zip(v.det.tolist(), v.human.tolist(), strict=True))
                          for v in m.views}
        stamps[m.frame] = m.ts
    return truth, views, stamps


def write_peer_logs(log_dir: Path, events: dict[str, list[dict]]) -> None:
    """One JSON-lines file of events per robot."""
    from peer.logs import write_event_log

    log_dir.mkdir(parents=True, exist_ok=True)
    for r, evs in events.items():
        write_event_log(log_dir / f"{r}.jsonl", evs)
    print(f"peer logs in {log_dir}")


def report(summary: dict, json_path: Path | None, codes: dict[str, int | None],
           log_dir: Path) -> int:
    """Print the table, write the JSON; exit status 1 when a process did not exit cleanly."""
    from peer.scoring import format_table

    print()
    print(format_table(summary))
    if json_path:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(summary, indent=2))
        print(f"\nwrote {json_path}")
    bad = {k: v for k, v in codes.items() if v not in (0, None)}
    if bad:
        print(f"non-zero exit codes: {bad} (logs in {log_dir})", file=sys.stderr)
    return 0 if not bad else 1


def memory_summary(robots: list[str], memory: dict[str, dict[str, float]]) -> dict:
    """``pss_mib``: each robot peer's PSS at the end of the run, and their total; ``cpu_s``."""
    pss = {r: memory[r]["pss_mib"] for r in robots if "pss_mib" in memory.get(r, {})}
    cpu = {r: memory[r]["cpu_s"] for r in robots if memory.get(r, {}).get("cpu_s") is not None}
    return {"pss_mib": {**pss, "peers_total": round(sum(pss.values()), 1)},
            "sim_pss_mib": memory.get("sim", {}).get("pss_mib"),
            # CPU seconds each process used over the whole run (start-up included).
            "cpu_s": {**cpu, "peers_total": round(sum(cpu.values()), 1),
                      "sim": memory.get("sim", {}).get("cpu_s")}}


def swarm_spec(args: argparse.Namespace, cam: CameraOptions, weights: str | None,
               world: WorldOptions | None = None):
    """The local swarm of the parsed demo arguments: the camera and world options go to the
    sim bridge, the detector also to every peer (it picks the bank trained for that
    detector)."""
    from peer.launch import SwarmSpec

    world = world or world_options(args)
    ros2_peer, ros2_sim = [], []
    if getattr(args, "ros2", False):
        ros2_peer = ["--ros2-input", args.ros2_input, "--scene-workers", str(args.humans)]
        ros2_sim = ["--ros2"]
    return SwarmSpec(robots=args.robots, humans=args.humans, scenario=args.scenario,
                     seconds=args.seconds, drop=args.drop, seed=args.seed, port=args.port,
                     fleet=args.fleet, weights=weights,
                     peer_args=["--detector", cam.detector, "--identity",
                                "frame" if world.ids == "oracle" else "track", *ros2_peer,
                                *(["--delay-ms", f"{args.delay_ms:g}"] if args.delay_ms else []),
                                *args.peer_arg],
                     sim_args=["--rate", f"{args.rate:g}", *cam.argv(), *world.argv(),
                               *ros2_sim, "--frame-gap-ms", f"{demo_frame_gap_ms(args.robots):g}"])


# More peers than this many per core, all on this host: the sim spaces a tick's frames
# (sim_bridge.bridge.BridgeConfig.frame_gap_ms) so that they do not all wake at once.
PEERS_PER_CORE_AT_ONCE = 2
CROWDED_FRAME_GAP_MS = 2.0


def demo_frame_gap_ms(robots: int, cores: int | None = None) -> float:
    """The gap between a tick's robot frames for a demo of ``robots`` peers on this host: 0
    (back to back) while the host has a core for every two of them; else 2 ms, which took
    `late` on 16 robots from 30-39 % to 6 % (docs/deploy.md). A gap costs the first robots
    of a tick the wait for the last ones: 9 ms of p50 on the 4-robot demo."""
    import os

    cores = cores or os.cpu_count() or 1
    return CROWDED_FRAME_GAP_MS if robots > PEERS_PER_CORE_AT_ONCE * cores else 0.0


def _open_session(connect: str, listen: str, secure: str | None = None):
    """The demo's own session (it scores against sim/truth): as the fleet's watch member
    when the swarm is secure."""
    import zenoh

    if secure:
        from peer.fleet.runtime import session_config

        return zenoh.open(session_config(Path(secure) / "watch", [listen], [connect]))
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(False))
    conf.insert_json5("listen/endpoints", json.dumps([listen]))
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    return zenoh.open(conf)
