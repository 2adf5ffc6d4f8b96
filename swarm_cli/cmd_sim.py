"""``swarm sim``: the simulated factory as its own process, publishing at 10 Hz wall clock."""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
from collections.abc import Callable
from typing import IO, Any

from peer.fleet.runtime import add_secure_arg
from peer.zenoh_args import add_zenoh_args
from swarm_cli.camera_args import add_camera_args, camera_options
from swarm_cli.errors import usage_error
from swarm_cli.signals import stop_on_signals
from swarm_cli.world_args import add_world_args, world_options

log = logging.getLogger("swarm.sim")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "sim", help="run the sim bridge: publish every robot's frames and the truth",
        description="Publishes each robot's FrameMsg on swarm/<fleet>/sim/<robot>/frame and "
                    "the TruthMsg on swarm/<fleet>/sim/truth at --rate Hz wall clock.")
    p.add_argument("--scenario", type=int, default=3, choices=[1, 2, 3])
    p.add_argument("--robots", type=int, default=4, help="number of robots r1..rN")
    p.add_argument("--humans", type=int, default=1)
    p.add_argument("--seconds", type=float, default=60.0, help="episode length")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--fleet", default="default")
    p.add_argument("--rate", type=float, default=10.0, help="frames per second (default 10)")
    p.add_argument("--frame-gap-ms", type=float, default=None, metavar="MS",
                   help="the robots' frames of one tick leave this far apart, as separate "
                        "cameras do (default 0: all at once; at most half a tick in all; swarm "
                        "demo sets 2 for more than two peers per core)")
    p.add_argument("--layout", default="default", help="layout name or JSON file")
    p.add_argument("--wait-robots", type=int, default=0, metavar="N",
                   help="before the first frame, wait until N robot peers are alive")
    p.add_argument("--wait-s", type=float, default=30.0,
                   help="give up waiting for robots after this many seconds")
    add_camera_args(p)
    add_world_args(p)
    p.add_argument("--save-images", default=None, metavar="DIR",
                   help="write what each robot's camera sees: DIR/<robot>/frame_<n>.png")
    p.add_argument("--save-every", type=int, default=10, metavar="N",
                   help="with --save-images: every N-th frame only (default 10: 1 per second)")
    p.add_argument("--save-max", type=int, default=1000, metavar="N",
                   help="with --save-images: at most N images in all (default 1000)")
    p.add_argument("--ros2", action="store_true",
                   help="publish each robot's camera info, pose, detections (and image, with "
                        "--detector pixels) as ROS 2 messages in rmw_zenoh's layout under "
                        "/<robot>, instead of the frame message (docs/ros2.md)")
    p.add_argument("--ros2-domain", type=int, default=0, help="ROS_DOMAIN_ID (default 0)")
    p.add_argument("--site-connect", action="append", default=[], metavar="ROBOTS=ENDPOINT",
                   help="publish the frames of these robots (comma-separated) through their "
                        "own client session to ENDPOINT, their site's router (repeatable; "
                        "deploy/sites-netns.sh)")
    p.add_argument("--truth-log", default=None, metavar="FILE",
                   help="also write each frame's truth as one JSON line (frame, ts, per robot "
                        "the workers it detects) to FILE, for scoring a run")
    add_secure_arg(p, "the member sim")
    add_zenoh_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from peer.fleet.runtime import apply_secure
    from peer.linkwatch import LinkWatch
    from peer.zenoh_args import open_session, zenoh_config
    from sim_bridge.bridge import BridgeConfig, run_bridge

    try:
        apply_secure(args, "sim")
        cam = camera_options(args)
        cfg = BridgeConfig(fleet=args.fleet, scenario=args.scenario, robots=args.robots,
                           humans=args.humans, seconds=args.seconds, seed=args.seed,
                           rate_hz=args.rate, layout=args.layout, wait_robots=args.wait_robots,
                           **({} if args.frame_gap_ms is None
                              else {"frame_gap_ms": args.frame_gap_ms}),
                           wait_s=args.wait_s, detector=cam.detector,
                           blur_kernel_px=cam.blur_kernel_px, noise_std_8bit=cam.noise_std_8bit,
                           degrade_robots=cam.degrade_robots, save_images_dir=args.save_images,
                           save_every=args.save_every, save_max=args.save_max,
                           ros2=args.ros2, ros2_domain=args.ros2_domain,
                           **world_options(args).kwargs())
        cfg.world()  # a bad --layout or scenario fails here, before any session opens
        sites = [site_connect(text) for text in args.site_connect]
        truth_log = open_truth_log(args.truth_log)
        zconf = zenoh_config(args)
        session = open_session(zconf)
    except (ValueError, OSError) as exc:
        return usage_error("sim", str(exc))
    stop = stop_on_signals()
    with session, contextlib.ExitStack() as closing:
        if truth_log is not None:
            closing.enter_context(truth_log)
        links = LinkWatch.for_config(session, zconf, "sim").start()
        try:
            robot_sessions = {}
            for robots, endpoint in sites:
                s = open_session(site_config(args, endpoint))
                closing.callback(s.close)
                robot_sessions.update(dict.fromkeys(robots, s))
            n = run_bridge(session, cfg, stop, robot_sessions=robot_sessions,
                           on_truth=truth_writer(truth_log) if truth_log else None)
        except ValueError as exc:
            return usage_error("sim", str(exc))
        finally:
            links.stop()
    log.info("sim: published %d frames", n)
    return 0


def site_connect(text: str) -> tuple[list[str], str]:
    """``r1,r2=tcp/10.79.1.1:7447`` -> (["r1", "r2"], "tcp/10.79.1.1:7447")."""
    robots, sep, endpoint = text.partition("=")
    names = [r.strip() for r in robots.split(",") if r.strip()]
    if not sep or not names or "/" not in endpoint:
        raise ValueError(f"--site-connect {text}: expected ROBOTS=ENDPOINT, e.g. "
                         "r1,r2=tcp/10.79.1.1:7447")
    return names, endpoint.strip()


def site_config(args: argparse.Namespace, endpoint: str) -> Any:
    """The sim's own config (file, --secure member, --cfg), as a client of one site router."""
    from peer.zenoh_args import zenoh_config

    conf = zenoh_config(args)
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("listen/endpoints", json.dumps([]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


def open_truth_log(path: str | None) -> IO[str] | None:
    if path is None:
        return None
    from pathlib import Path

    from swarm_cli.errors import check_output_file

    check_output_file("--truth-log", Path(path))
    return open(path, "w")  # closed by the caller's ExitStack


def truth_writer(out: IO[str]) -> Callable[[Any], None]:
    def write(tm: Any) -> None:
        seen = {v.robot: sorted({int(h) for h in v.human}) for v in tm.views}
        out.write(json.dumps({"frame": tm.frame, "ts": round(tm.ts, 3), "seen": seen}) + "\n")
        out.flush()
    return write
