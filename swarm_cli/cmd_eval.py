"""``swarm eval``: accuracy of the model bank on fresh simulated episodes, beside the paper's.

``swarm eval scenarios`` prints the paper's Table 1 layout for scenarios 1, 2, 3 and writes
``{"rows": [{"scenario": s, "gnn": ..., ...}]}`` (fractions) with ``--json``.
``swarm eval noise`` runs the camera-noise study (swarm.studies.noise, docs/camera.md).
``swarm eval baselines`` prints the scenario-3 model comparison (GNN, ego, collective, CVM,
1D-CNN, collective + consensus).
``swarm eval ceiling`` trains a GRU on the worker's true state instead of perception: what a
perfect view with the same window reaches (swarm.studies.ceiling).
``swarm eval association`` runs every robot's tracker and fleet ids on anonymous frames with
pose noise and scores them against the truth (sim_bridge.association_eval, docs/association.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import sys
import time
from pathlib import Path
from typing import Any

from swarm.seeds import derived_seed
from swarm.tracking.naming import NAMINGS
from swarm_cli.camera_args import CameraOptions, add_camera_args, camera_options
from swarm_cli.cmd_train import add_world_args, world_spec
from swarm_cli.world_args import DEFAULT_POSE_NOISE, parse_pose_noise

log = logging.getLogger("swarm.eval")

COLUMNS = [("GNN", "gnn"), ("Ego t", "ego_t"), ("Ego [1,n]", "ego_h"),
           ("Coll. t", "collective_t"), ("Coll. [1,n]", "collective_h"),
           ("Consensus", "consensus"), ("CVM", "cvm"), ("1D-CNN", "cnn1d")]
ROW_KEYS = [k for _, k in COLUMNS]


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval", help="evaluate the model bank on fresh episodes")
    sub = p.add_subparsers(dest="study", required=True, metavar="STUDY")
    for name, help_, default_scen in (
            ("scenarios", "accuracy per scenario (the paper's Table 1)", [1, 2, 3]),
            ("baselines", "model comparison on scenario 3", [3])):
        q = sub.add_parser(name, help=help_)
        add_world_args(q, 30)
        q.set_defaults(scenarios=default_scen)
        q.add_argument("--weights", default=None, help="model bank (default: packaged)")
        q.add_argument("--json", type=Path, default=None, metavar="PATH")
        q.add_argument("--workers", type=int, default=None, help="simulator worker processes")
        add_camera_args(q)
        q.set_defaults(func=run_scenarios if name == "scenarios" else run_baselines)
    q = sub.add_parser("noise", help="camera noise study, static 3 robots (the paper's table)",
                       description="Scenario 2, 3 robots on the pixel detector, ONE robot's "
                                   "camera damaged at four levels (docs/camera.md).")
    q.add_argument("--seed", type=int, default=0, help="seed of the episodes")
    q.add_argument("--episodes", type=int, default=6, help="episodes per level")
    q.add_argument("--seconds", type=float, default=30.0, help="length of one episode")
    q.add_argument("--ego-robot", default="r1", help="the robot whose camera is damaged")
    q.add_argument("--levels", type=int, nargs="+", default=None, metavar="I",
                   help="only these of the four levels (1 = clean .. 4 = nearly blind)")
    q.add_argument("--weights", default=None, help="model bank (default: packaged)")
    q.add_argument("--json", type=Path, default=None, metavar="PATH")
    q.add_argument("--workers", type=int, default=None, help="simulator worker processes")
    q.add_argument("--threads", type=int, default=1, help="torch threads")
    q.set_defaults(func=run_noise)

    q = sub.add_parser("detection", help="pixel detector against the geometric one, per noise "
                                         "level (every camera damaged)")
    q.add_argument("--seed", type=int, default=0, help="seed of the episodes")
    q.add_argument("--episodes", type=int, default=3, help="episodes (seeds seed..seed+E-1)")
    q.add_argument("--seconds", type=float, default=30.0, help="length of one episode")
    q.add_argument("--scenario", type=int, default=2, choices=[1, 2, 3])
    q.add_argument("--robots", type=int, default=3)
    q.add_argument("--json", type=Path, default=None, metavar="PATH")
    q.set_defaults(func=run_detection)
    q = sub.add_parser("ceiling", help="a GRU on the worker's TRUE state: how far perfect "
                                       "perception takes this window (swarm.studies.ceiling)")
    q.add_argument("--scenario", type=int, default=3, choices=[1, 2, 3])
    q.add_argument("--seed", type=int, default=1000,
                   help="seed of the test episodes (the walks of `swarm eval scenarios --seed`)")
    q.add_argument("--episodes", type=int, default=30, help="test episodes")
    q.add_argument("--train-episodes", type=int, nargs="+", default=[40], metavar="N",
                   help="training sizes to report (the shipped bank has 42 of each scenario)")
    q.add_argument("--train-seed", type=int, default=0,
                   help="seed of the training data (the walks of `swarm train --seed`)")
    q.add_argument("--window-s", type=float, default=2.0)
    q.add_argument("--frames", type=int, default=10)
    q.add_argument("--repeats", type=int, default=1, metavar="K",
                   help="GRUs per cell from different initial weights: the mean (min-max)")
    q.add_argument("--json", type=Path, default=None, metavar="PATH")
    q.add_argument("--threads", type=int, default=1, help="torch threads")
    q.set_defaults(func=run_ceiling)
    q = sub.add_parser("association", help="who is who: tracking and fleet ids against the "
                                           "truth (IDF1, MOTA, id switches, agreement)")
    q.add_argument("--seed", type=int, default=1000, help="seed of the episodes")
    q.add_argument("--episodes", type=int, default=10, help="episodes per scenario")
    q.add_argument("--humans", type=int, default=3, help="workers in the hall")
    q.add_argument("--robots", type=int, default=4)
    q.add_argument("--scenario", type=int, nargs="+", default=[3], choices=[1, 2, 3],
                   dest="scenarios")
    q.add_argument("--seconds", type=float, default=60.0, help="length of one episode")
    q.add_argument("--same-clothes", action="store_true",
                   help="every worker in the same clothing colour: position has to carry it")
    q.add_argument("--pose-noise", type=parse_pose_noise, default=DEFAULT_POSE_NOISE,
                   metavar="M,DEG", help="localisation error of the association run "
                                         "(default %(default)s; the oracle run has none)")
    q.add_argument("--report-delay-ms", type=float, default=0.0, metavar="MS",
                   help="the others' track reports reach each robot this late (whole frames "
                        "of 100 ms; default 0: by its next frame)")
    q.add_argument("--naming", choices=NAMINGS, default=NAMINGS[0],
                   help="how the robots name workers fleet-wide: replica, a fleet tracker "
                        "every robot runs over all robots' reports (default); rules, the "
                        "naming rules over each robot's own tracks (ablation)")
    q.add_argument("--weights", default=None, help="model bank (default: packaged)")
    q.add_argument("--workers", type=int, default=1, help="episode worker processes")
    q.add_argument("--json", type=Path, default=None, metavar="PATH")
    q.set_defaults(func=run_association)
    from swarm_cli.cmd_studies import register_studies

    register_studies(sub)


def _pct(x: float) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}"


def eval_spec(args: argparse.Namespace, scenario: int, cam: CameraOptions) -> Any:
    """The episodes of one scenario, their detections from the chosen detector and damage."""
    return dataclasses.replace(world_spec(args, scenario), detector=cam.detector,
                               blur_kernel_px=cam.blur_kernel_px,
                               noise_std_8bit=cam.noise_std_8bit,
                               degrade_robots=cam.degrade_robots)


def evaluate_scenarios(args: argparse.Namespace) -> list[dict[str, Any]]:
    import torch

    from sim_bridge.dataset import generate_episodes
    from swarm.bundle import ModelBank
    from swarm.evaluate import evaluate

    torch.set_num_threads(args.threads)
    cam = camera_options(args)
    bank = ModelBank.load(args.weights)
    rows = []
    for s in args.scenarios:
        t0 = time.perf_counter()
        eps = generate_episodes(eval_spec(args, s, cam), args.episodes,
                                seed=derived_seed(args.seed, s, "eval"), workers=args.workers,
                                progress=True, desc=f"scenario {s}")
        t1 = time.perf_counter()
        res = evaluate(bank, eps)
        log.info("scenario %d: generated in %.0f s, evaluated in %.0f s", s, t1 - t0,
                 time.perf_counter() - t1)
        row: dict[str, Any] = {"scenario": s}
        row.update({k: (None if math.isnan(v) else round(float(v), 4)) if isinstance(v, float)
                    else v for k, v in res.items()})
        rows.append(row)
    return rows


def _camera_ok(args: argparse.Namespace) -> bool:
    try:
        camera_options(args)
    except ValueError as exc:
        print(f"swarm eval: {exc}", file=sys.stderr)
        return False
    return True


def _write(args: argparse.Namespace, payload: dict[str, Any]) -> None:
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2))
        log.info("wrote %s", args.json)


def run_scenarios(args: argparse.Namespace) -> int:
    from swarm import paper

    if not _camera_ok(args):
        return 2
    rows = evaluate_scenarios(args)
    print(f"Accuracy %, ours (paper); {args.episodes} episodes per scenario, "
          f"{args.robots} robots, seed {args.seed}")
    print("| Scenario | " + " | ".join(c for c, _ in COLUMNS) + " |")
    print("|---" * (len(COLUMNS) + 1) + "|")
    for row in rows:
        ref = paper.SCENARIOS.get(row["scenario"], {})
        cells = [f"{_pct(row.get(k))} ({ref[k]:.1f})" if k in ref else _pct(row.get(k))
                 for k in ROW_KEYS]
        print(f"| {row['scenario']} | " + " | ".join(cells) + " |")
    _write(args, {"rows": rows, "seed": args.seed, "episodes": args.episodes,
                  "robots": args.robots, "humans": args.humans,
                  "camera": dataclasses.asdict(camera_options(args))})
    return 0


def run_baselines(args: argparse.Namespace) -> int:
    from swarm import paper

    if not _camera_ok(args):
        return 2
    rows = evaluate_scenarios(args)
    for row in rows:
        print(f"Scenario {row['scenario']}, accuracy at frame t (%); {args.episodes} episodes, "
              f"{args.robots} robots, seed {args.seed}")
        print("| # | Model | Ours | Paper |")
        print("|---|---|---|---|")
        for i, (name, key, ref) in enumerate(paper.BASELINES, 1):
            print(f"| {i} | {name} | {_pct(row.get(key))} | {ref:.2f} |")
        # Not in the paper: the CVM with the horizon that scored best on training data.
        print(f"| - | CVM, horizon tuned on training data | {_pct(row.get('cvm_tuned'))} | - |")
    _write(args, {"rows": rows, "seed": args.seed, "episodes": args.episodes,
                  "robots": args.robots, "humans": args.humans,
                  "camera": dataclasses.asdict(camera_options(args))})
    return 0


def run_noise(args: argparse.Namespace) -> int:
    import torch

    from sim_bridge.noise_episodes import record_levels
    from swarm.bundle import ModelBank
    from swarm.studies.noise import (
        NOISE_LEVELS,
        NoiseEvalConfig,
        noise_report_markdown,
        run_noise_eval,
    )

    try:
        picked = args.levels or list(range(1, len(NOISE_LEVELS) + 1))
        if any(not 1 <= i <= len(NOISE_LEVELS) for i in picked):
            raise ValueError(f"--levels are 1..{len(NOISE_LEVELS)}, got {picked}")
        cfg = NoiseEvalConfig(seed=args.seed, episodes=args.episodes, seconds=args.seconds,
                              ego_robot=args.ego_robot, workers=args.workers,
                              levels=tuple(NOISE_LEVELS[i - 1] for i in picked))
    except ValueError as exc:
        print(f"swarm eval noise: {exc}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    bank = ModelBank.load(args.weights)
    payload = run_noise_eval(bank, cfg, record_levels, progress=True)
    print(noise_report_markdown(cfg, payload))
    _write(args, payload)
    return 0


def run_ceiling(args: argparse.Namespace) -> int:
    import torch

    from sim_bridge.true_state import record
    from swarm.studies.ceiling import CeilingConfig
    from swarm.studies.registry import ON_REQUEST
    from swarm.window import WindowConfig

    try:
        cfg = CeilingConfig(scenario=args.scenario, train_episodes=tuple(args.train_episodes),
                            test_episodes=args.episodes,
                            train_seed=derived_seed(args.train_seed, args.scenario, "train"),
                            test_seed=derived_seed(args.seed, args.scenario, "eval"),
                            window=WindowConfig(args.window_s, args.frames),
                            repeats=args.repeats)
    except ValueError as exc:
        print(f"swarm eval ceiling: {exc}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    rows = ON_REQUEST["ceiling"](cfg, record)
    sizes = sorted(set(args.train_episodes))
    runs = "" if args.repeats == 1 else f", mean (min-max) of {args.repeats} GRUs"
    print(f"Scenario {args.scenario}: a GRU on the worker's true state, window "
          f"{args.window_s:g} s / {args.frames} frames, accuracy % at frame t on "
          f"{args.episodes} test episodes (seed {args.seed}), by training episodes{runs}")
    print("| True state seen | " + " | ".join(f"{n} episodes" for n in sizes) + " |")
    print("|---" * (len(sizes) + 1) + "|")
    for names in dict.fromkeys(r["features"] for r in rows):
        cells = [_ceiling_cell(next(r for r in rows
                                    if r["features"] == names and r["train_episodes"] == n))
                 for n in sizes]
        print(f"| {names} | " + " | ".join(cells) + " |")
    _write(args, {"rows": rows, "scenario": args.scenario, "seed": args.seed,
                  "episodes": args.episodes, "train_seed": args.train_seed,
                  "window_s": args.window_s, "frames": args.frames,
                  "repeats": args.repeats})
    return 0


def _ceiling_cell(row: dict[str, Any]) -> str:
    if len(row["accuracies"]) == 1:
        return _pct(row["accuracy"])
    return (f"{_pct(row['accuracy'])} ({_pct(row['accuracy_min'])}-"
            f"{_pct(row['accuracy_max'])})")


def run_association(args: argparse.Namespace) -> int:
    from sim_bridge.association_eval import FRAME_MS, AssociationEvalConfig, evaluate_association
    from swarm.bundle import ModelBank

    try:
        cfg = AssociationEvalConfig(
            scenarios=tuple(args.scenarios), episodes=args.episodes, humans=args.humans,
            robots=args.robots, seconds=args.seconds, seed=args.seed,
            same_clothes=args.same_clothes, pose_noise_m=args.pose_noise[0],
            pose_noise_deg=args.pose_noise[1], report_delay_ms=args.report_delay_ms,
            workers=args.workers, naming=args.naming)
    except ValueError as exc:
        print(f"swarm eval association: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows = evaluate_association(ModelBank.load(args.weights), cfg)
    late = f", reports {cfg.report_delay_frames * FRAME_MS:g} ms late" \
        if cfg.report_delay_ms else ""
    print(f"Association, {cfg.humans} workers{' dressed alike' if cfg.same_clothes else ''}, "
          f"{cfg.robots} robots, pose noise {cfg.pose_noise_m:g} m / {cfg.pose_noise_deg:g} "
          f"deg, {cfg.episodes} episodes per scenario, seed {cfg.seed}{late}, fleet ids by "
          f"{cfg.naming} "
          f"({time.perf_counter() - t0:.0f} s)")
    print("| Scenario | IDF1 | MOTA | id switches | agreement | consensus | consensus (oracle) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['idf1']:.3f} | {r['mota']:.3f} | {r['id_switches']} | "
              f"{r['agreement']:.3f} | {_pct(r['consensus'])} | "
              f"{_pct(r['consensus_oracle'])} |")
    for r in rows:
        n = r["naming"]
        print(f"scenario {r['scenario']}: IDF1 {n['idf1_tracks']:.3f} with every track named by "
              f"its worker (the trackers' bound); detections named by a second id of their "
              f"worker {_pct(n['second_id_disputed'] + n['second_id_fleet_wide'])} % "
              f"({_pct(n['second_id_fleet_wide'])} fleet-wide), by another worker's id "
              f"{_pct(n['other_worker_id_disputed'] + n['other_worker_id_fleet_wide'])} % "
              f"({_pct(n['other_worker_id_fleet_wide'])} fleet-wide)")
        bound = ", ".join(f"{v:.3f} at {k} m" for k, v in r["position_ceiling"].items())
        print(f"scenario {r['scenario']}: position alone, an ideal tracker gets IDF1 {bound} (it "
              f"knows where every worker is and guesses who is who where two who stood "
              f"that close part)")
    _write(args, {"rows": rows})
    return 0


def run_detection(args: argparse.Namespace) -> int:
    """Detection half of the noise table, pooled over episodes: failed detections, human
    detection rate and the pixel detector's recall against the geometric detector."""
    from sim_bridge.noise_study import pooled_detection_study

    rows = pooled_detection_study(range(args.seed, args.seed + args.episodes),
                                  scenario=args.scenario, robots=args.robots,
                                  seconds=args.seconds)
    print(f"Pixel detector, scenario {args.scenario}, {args.robots} robots, every camera "
          f"damaged, {args.episodes} x {args.seconds:g} s, seeds {args.seed}..")
    print("| blur | noise | robot-frames | failed detections | human detection | "
          "geometric detection | recall vs geometric |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['blur']} | {r['noise']:g} | {r['robot_frames']} | "
              f"{_pct(r['failed_detections'])} | {_pct(r['human_detection_rate'])} | "
              f"{_pct(r['geometric_human_detection_rate'])} | "
              f"{_pct(r['recall_vs_geometric'])} |")
    _write(args, {"rows": rows, "seed": args.seed, "episodes": args.episodes,
                  "scenario": args.scenario, "robots": args.robots})
    return 0
