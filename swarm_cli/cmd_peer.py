"""``swarm peer``: run one robot peer (see peer/node.py and docs/deploy.md)."""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import time
from typing import Any

from peer.fleet.runtime import add_secure_arg
from peer.zenoh_args import add_zenoh_args
from swarm.detector_spec import SPEC_HELP
from swarm.tracking.naming import NAMINGS
from swarm_cli.errors import usage_error
from swarm_cli.signals import stop_on_signals

log = logging.getLogger("swarm.peer")

# How long a starting peer looks for another live holder of its robot id (the model bank
# loads meanwhile): on loopback and a LAN Zenoh's gossip links the peers within a few hundred
# ms; a holder met later is the running node's ClashWatch's (the younger one mutes). Measured
# start to liveliness token: docs/deploy.md (swarm bench --only peer_start_ms).
PROBE_MS = 800.0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "peer", help="run one robot peer on Zenoh",
        description="A robot peer: embeds its camera frames, exchanges embeddings and votes "
                    "with the other live robots, runs the consensus, publishes decisions.")
    p.add_argument("--robot", default=None,
                   help="robot id, e.g. r1 (with --secure: taken from the certificate; a "
                        "--robot that disagrees is an error)")
    p.add_argument("--fleet", default="default", help="fleet name (default: %(default)s)")
    p.add_argument("--drop", type=float, default=0.0, metavar="P",
                   help="drop each incoming message from another robot with probability P")
    p.add_argument("--delay-ms", type=float, default=0.0, metavar="MS",
                   help="hold each incoming message from another robot MS before handling it "
                        "(an emulated slow link; default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the drop draws")
    p.add_argument("--weights", default=None,
                   help="model bank: .npz (NumPy only) or .pt (loads torch); default "
                        "swarm/weights/default.npz")
    p.add_argument("--log-json", action="store_true", help="one JSON event per line on stdout")
    p.add_argument("--deadline-ms", type=float, default=40.0,
                   help="wait for the peers' embeddings of a frame at most this long")
    p.add_argument("--vote-deadline-ms", type=float, default=40.0,
                   help="wait for the peers' votes of a frame at most this long")
    p.add_argument("--grace-ms", type=float, default=None,
                   help="wait this long for peers that did not report a human in the previous "
                        "frame (default: adapted to the observed delivery times; "
                        "= --deadline-ms: wait for every live peer)")
    p.add_argument("--summary-every", type=float, default=10.0, metavar="S",
                   help="summary event every S seconds (0: only at exit)")
    p.add_argument("--identity", choices=("track", "frame"), default="track",
                   help="track: name the frame's persons with this robot's tracker and the "
                        "fleet ids the robots agree on (default); frame: trust the frame's "
                        "track ids (a sim run with --ids oracle, or a detector that "
                        "re-identifies)")
    p.add_argument("--naming", choices=NAMINGS, default=NAMINGS[0],
                   help="with --identity track, how the workers get fleet ids: replica, a "
                        "fleet tracker every robot runs over all robots' reports (default); "
                        "rules, the naming rules over this robot's own tracks (ablation). "
                        "Every peer of a fleet must use the same")
    p.add_argument("--late-frames", type=int, default=2, metavar="N",
                   help="drop own frames (and rounds) more than N frames behind the newest "
                        "one received, undecided, counted late (default: %(default)s)")
    p.add_argument("--detector", default="geometric", metavar="DETECTOR",
                   help=f"the detector feeding this robot's frames ({SPEC_HELP}): selects the "
                        "bank swarm/weights/<geometric|pixels|onnx>.pt when one exists (else "
                        "default.pt, with a warning); reported in the info JSON")
    p.add_argument("--probe-ms", type=float, default=PROBE_MS, metavar="MS",
                   help="look this long for another live holder of the robot id before "
                        "declaring the liveliness token (default: %(default)s)")
    g = p.add_argument_group("ROS 2 (rmw_zenoh layout, docs/ros2.md)")
    g.add_argument("--ros2-input", choices=("detections", "images"), default=None,
                   help="take this robot's frames from ROS 2 topics instead of the sim's "
                        "frame message, and publish the decisions as ROS 2 messages")
    g.add_argument("--ros2-namespace", default=None, metavar="NS",
                   help="the robot's ROS namespace (default: /<robot>)")
    g.add_argument("--ros2-domain", type=int, default=0, help="ROS_DOMAIN_ID (default 0)")
    g.add_argument("--ros2-rate", type=float, default=10.0, metavar="HZ",
                   help="frame slots: frame index = round(stamp * HZ) (default 10)")
    g.add_argument("--ros2-tolerance-ms", type=float, default=50.0,
                   help="largest stamp difference between a frame and its pose / CameraInfo")
    g.add_argument("--camera-height-m", type=float, default=1.4,
                   help="the camera's height above the floor (not in CameraInfo)")
    g.add_argument("--camera-range-m", type=float, default=16.0,
                   help="the detector's range (beyond it nothing is reported)")
    g.add_argument("--scene-workers", type=int, default=1,
                   help="workers expected in the scene (visibility's denominator)")
    add_secure_arg(p, "a robot")
    add_zenoh_args(p)
    p.set_defaults(func=run)


def _ros2_config(args: argparse.Namespace, robot: str) -> Any:
    if args.ros2_input is None:
        return None
    from peer.ros2_input import Ros2InputConfig

    return Ros2InputConfig(namespace=args.ros2_namespace or f"/{robot}",
                           domain=args.ros2_domain, input=args.ros2_input,
                           rate_hz=args.ros2_rate, tolerance_ms=args.ros2_tolerance_ms,
                           camera_height_m=args.camera_height_m,
                           camera_range_m=args.camera_range_m,
                           scene_workers=args.scene_workers,
                           # The images input runs the --detector named (pixels or an ONNX
                           # export); with the default geometric one, the pixel detector.
                           image_detector="pixels" if args.detector == "geometric"
                           else args.detector)


def run(args: argparse.Namespace) -> int:
    from peer.config import PeerConfig
    from peer.fleet.runtime import apply_secure
    from peer.zenoh_args import open_session, zenoh_config

    try:
        # The fleet's files are checked before anything else (and before any session opens).
        member = apply_secure(args, "robot", args.robot)
        robot = member.id if member is not None else args.robot
        if robot is None:
            raise ValueError("--robot is required (or --secure DIR: the certificate names it)")
        cfg = PeerConfig(robot=robot, fleet=args.fleet, drop=args.drop, delay_ms=args.delay_ms,
                         seed=args.seed,
                         weights=args.weights, log_json=args.log_json,
                         deadline_ms=args.deadline_ms, vote_deadline_ms=args.vote_deadline_ms,
                         grace_ms=args.grace_ms, late_frames=args.late_frames,
                         summary_every_s=args.summary_every, detector=args.detector,
                         identity=args.identity, naming=args.naming, ros2=_ros2_config(args, robot))
        if not 0.0 <= args.probe_ms <= 60_000.0:
            raise ValueError(f"--probe-ms must be within [0, 60000], got {args.probe_ms}")
        zconf = zenoh_config(args)
    except ValueError as exc:
        return usage_error("peer", str(exc))

    stop = stop_on_signals(lambda signum: log.info("%s: signal %d, stopping", cfg.robot, signum))

    from peer.identity import StartProbe

    # The session first: a bad endpoint fails fast, and the search for another holder of
    # this robot id runs while the peer's modules and the model bank load.
    try:
        session = open_session(zconf)
    except ValueError as exc:
        return usage_error("peer", str(exc))
    handed_over = False
    try:
        probe = StartProbe(session, cfg.fleet, cfg.robot)
        probe_until = time.monotonic() + args.probe_ms / 1000.0
        from peer.engine import Engine
        from peer.logs import EventLog
        from peer.node import PeerNode

        perception = _load_perception(cfg)
        if isinstance(perception, str):
            return usage_error("peer", perception)
        clash = probe.wait(probe_until)
        if clash is not None:
            return usage_error("peer", f"robot id {cfg.robot} is already in use in fleet "
                               f"{cfg.fleet}: {clash}; refusing to start (stop the other "
                               "process, or pick another --robot)")
        if stop.is_set():
            return 0
        engine = Engine(cfg, perception, EventLog(cfg.robot, json_lines=cfg.log_json))
        handed_over = True  # the node closes the session
        return PeerNode(engine, zconf, session=session).run(stop)
    finally:
        if not handed_over:
            with contextlib.suppress(Exception):
                session.close()
        # Stopping: a second Ctrl-C during shutdown must not turn exit 0 into a traceback.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _load_perception(cfg: Any) -> Any:
    """The model bank behind the robot's perception, or the line that says why not."""
    from peer.perception import RuntimePerception

    try:
        return RuntimePerception(cfg.robot, cfg.weights, cfg.torch_threads,
                                 detector=cfg.detector)
    except (OSError, ValueError, RuntimeError) as exc:
        where = f"--weights {cfg.weights}" if cfg.weights else "the packaged model bank"
        text = str(exc)
        if cfg.weights and text.startswith(f"{cfg.weights}: "):
            text = text[len(cfg.weights) + 2:]
        return f"{where}: {text}"
