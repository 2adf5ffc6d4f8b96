"""``swarm dataset``: generate simulated episodes, summarise a data set, draw a preview."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from swarm.detector_spec import SPEC_HELP
from swarm_cli.world_args import add_world_args, world_options

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("dataset", help="generate or summarise a simulated data set",
                       description="Generate episodes of a scenario into DIR/{train,val,test}, "
                                   "or summarise one with --stats.")
    p.add_argument("--scenario", type=int, choices=(1, 2, 3), default=3)
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--robots", type=int, default=4)
    p.add_argument("--humans", type=int, default=1)
    p.add_argument("--seconds", type=float, default=60.0, help="length of one episode")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--layout", default="default", help="shipped layout name or a JSON path")
    p.add_argument("--quality", type=float, default=1.0,
                   help="geometric detector image quality in (0, 1]; 1 is a clean image")
    p.add_argument("--detector", default="geometric", metavar="DETECTOR",
                   help=f"{SPEC_HELP}. geometric: detections from the world (default); pixels: "
                        "rendered camera images and detection from the image alone "
                        "(docs/camera.md); onnx: your YOLO export on those images")
    p.add_argument("--blur", type=int, default=0, metavar="K",
                   help="with an image detector: Gaussian blur kernel, odd px (0 = none)")
    p.add_argument("--noise", type=float, default=0.0, metavar="S",
                   help="with an image detector: white noise std, 8-bit intensity units")
    add_world_args(p, ids_help="; recorded in dataset.json: episodes are always keyed by the "
                               "true worker, with the pose noise given")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default 2)")
    p.add_argument("--out", type=Path, help="directory to write the data set to")
    p.add_argument("--preview", type=Path, help="draw the first episode top-down into this PNG")
    p.add_argument("--stats", type=Path, metavar="DIR", help="summarise the data set in DIR")
    p.add_argument("--json", action="store_true", help="with --stats: print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from sim_bridge.dataset import dataset_stats, generate_dataset
    from sim_bridge.episodes import EpisodeSpec, record_episode
    from sim_bridge.preview import save_preview
    from swarm.seeds import episode_seeds

    if args.stats is not None:
        stats = dataset_stats(args.stats)
        if args.json:
            print(json.dumps(stats, indent=2))
        else:
            _print_stats(stats)
        return 0
    if args.out is None and args.preview is None:
        print("swarm dataset: give --out DIR (and/or --preview PNG), or --stats DIR",
              file=sys.stderr)
        return 2
    try:
        spec = EpisodeSpec(scenario=args.scenario, robots=args.robots, humans=args.humans,
                           seconds=args.seconds, layout=args.layout, quality=args.quality,
                           detector=args.detector, blur_kernel_px=args.blur,
                           noise_std_8bit=args.noise, **world_options(args).kwargs())
        if spec.detector != "geometric":
            from sim_bridge.degrade import DegradeConfig

            DegradeConfig(blur_kernel_px=args.blur, noise_std_8bit=args.noise)
    except ValueError as e:
        print(f"swarm dataset: {e}", file=sys.stderr)
        return 2
    if args.out is not None:
        out = generate_dataset(args.out, spec, args.episodes, args.seed, workers=args.workers)
        log.info("wrote %d episodes to %s", args.episodes, out)
    if args.preview is not None:
        ep = record_episode(spec.training().world(), episode_seeds(args.seed, 1)[0], spec.seconds)
        log.info("preview of episode 0 written to %s", save_preview(ep, args.preview))
    return 0


def _print_stats(s: dict) -> None:
    print(f"episodes {s['episodes']}  robots {s['robots']}  humans {s['humans']}  "
          f"frames/robot {s['frames']}")
    print(f"labels (storage, workstation, assembly, manufacturing): {s['label_counts']}")
    print(f"walking share {s['walking_share']:.2f}  mean visibility {s['mean_visibility']:.3f}  "
          f"human detection rate {s['human_detection_rate']:.3f}  "
          f"mean nodes {s['mean_nodes']:.2f}")
    print("per robot detection rate: " + "  ".join(
        f"{k} {v:.2f}" for k, v in s["per_robot_detection_rate"].items()))
