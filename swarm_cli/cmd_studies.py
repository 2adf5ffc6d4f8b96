"""``swarm eval STUDY``: the paper's studies (swarm.studies), each on fresh episodes.

``swarm eval robots|loss|count|window|frames|humans|correlation --seed K --json PATH
[--out DIR] [--episodes E]`` runs one study; ``swarm eval all`` runs every study of
``swarm.studies.registry.STUDIES`` and writes docs/RESULTS.md and the figures (docs/figures/).
Evaluation episodes come from the simulator with seeds derived from K exactly as ``swarm eval
scenarios`` derives them (never the training seeds); banks beyond the shipped one are trained
on demand and cached under ``--cache`` (default ~/.cache/swarm).
"""

from __future__ import annotations

import argparse
import json
import logging
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from swarm.seeds import derived_seed

log = logging.getLogger("swarm.eval")

STUDY_HELP = {
    "robots": "per-robot breakdown of scenario 3 (Table 2) and the close-station confusion",
    "errors": "accuracy by seconds since the destination changed, walking vs dwelling",
    "loss": "static 4 robots under Bernoulli packet loss, in-process peers",
    "count": "accuracy against robot count 1..6",
    "window": "observation windows of 1, 2 and 3 s",
    "frames": "3, 5 and 10 frames per window",
    "humans": "three workers at once, per robot, model and worker",
    "correlation": "Spearman's rho of visibility and confidence against accuracy",
    "crowd": "8 robots, more than n_max: every peer into the mean, or the n_max - 1 best",
}


def register_studies(sub: argparse._SubParsersAction) -> None:
    from swarm.studies.registry import OWN_COMMAND, STUDIES

    for name in [*(n for n in STUDIES if n not in OWN_COMMAND), "all"]:
        q = sub.add_parser(name, help=STUDY_HELP.get(name, "every study, docs/RESULTS.md and "
                                                           "the figures"))
        q.add_argument("--seed", type=int, default=1000, help="seed of the fresh episodes")
        q.add_argument("--episodes", type=int, default=30, help="episodes per setting")
        q.add_argument("--json", type=Path, default=None, metavar="PATH")
        q.add_argument("--out", type=Path, default=Path("docs/figures") if name == "all"
                       else None, metavar="DIR", help="write figures (and loss logs) here")
        q.add_argument("--weights", default=None, help="model bank (default: packaged)")
        q.add_argument("--cache", type=Path, default=Path.home() / ".cache" / "swarm",
                       metavar="DIR", help="on-demand banks (default ~/.cache/swarm)")
        q.add_argument("--train-episodes", type=int, default=20,
                       help="on-demand training episodes per scenario")
        q.add_argument("--train-scenarios", type=int, nargs="+", default=[3], choices=[1, 2, 3])
        q.add_argument("--train-budget-s", type=float, default=None,
                       help="wall-clock cap per on-demand bank (default: none, epoch caps; "
                            "a time cap favours cheap variants and depends on the load)")
        q.add_argument("--train-epochs", type=int, nargs=3, default=[10, 5, 4],
                       metavar=("GCN", "GRU", "CNN"), help="epoch caps per on-demand bank")
        q.add_argument("--train-seed", type=int, default=0)
        q.add_argument("--workers", type=int, default=None, help="simulator worker processes")
        q.add_argument("--threads", type=int, default=2, help="torch threads")
        q.add_argument("--no-progress", action="store_true")
        if name in ("loss", "all"):
            q.add_argument("--drop", type=float, nargs="+", default=None,
                           help="loss probabilities (default 0 0.3)")
            q.add_argument("--loss-scenario", type=int, default=None, choices=[1, 2],
                           help="static-robot scenario of the loss study (default 1)")
            q.add_argument("--loss-episodes", type=int, default=10 if name == "all" else None,
                           help="episodes of the loss study (default: --episodes; 10 in all)")
        if name == "all":
            q.add_argument("--results", type=Path, default=Path("docs/RESULTS.md"))
            q.add_argument("--noise-episodes", type=int, default=6,
                           help="episodes per level of the camera-noise study")
            q.add_argument("--skip-noise", action="store_true",
                           help="leave out the camera-noise study (it renders images)")
        q.set_defaults(func=run_study, study_name=name)


def make_source(workers: int | None, progress: bool) -> Any:
    from sim_bridge.dataset import generate_episodes
    from sim_bridge.episodes import EpisodeSpec

    def source(*, scenario: int, robots: int, humans: int, episodes: int, seed: int,
               purpose: str, desc: str) -> list[Any]:
        return generate_episodes(EpisodeSpec(scenario=scenario, robots=robots, humans=humans),
                                 episodes, seed=derived_seed(seed, scenario, purpose),
                                 workers=workers, progress=progress, desc=desc)

    return source


def _context(args: argparse.Namespace) -> Any:
    from sim_bridge.episodes import GENERATOR_VERSION
    from sim_bridge.noise_episodes import record_levels
    from swarm.studies.context import StudyContext, TrainBudget

    opts: dict[str, Any] = {"drop": getattr(args, "drop", None),
                            "scenario": getattr(args, "loss_scenario", None),
                            "loss_episodes": getattr(args, "loss_episodes", None),
                            "noise_episodes": getattr(args, "noise_episodes", None),
                            "workers": args.workers}
    return StudyContext(
        source=make_source(args.workers, not args.no_progress), seed=args.seed,
        episodes=args.episodes, bank_path=args.weights, out=args.out, cache_dir=args.cache,
        train=TrainBudget(episodes=args.train_episodes, scenarios=tuple(args.train_scenarios),
                          budget_s=args.train_budget_s, seed=args.train_seed,
                          gcn_epochs=args.train_epochs[0], gru_epochs=args.train_epochs[1],
                          cnn_epochs=args.train_epochs[2]),
        progress=not args.no_progress, options=opts, data_version=GENERATOR_VERSION,
        sources={"noise_levels": record_levels})


def _command(argv_study: str, args: argparse.Namespace) -> str:
    parts = ["swarm", "eval", argv_study, "--seed", str(args.seed), "--episodes",
             str(args.episodes)]
    if getattr(args, "drop", None):
        parts += ["--drop", *map(str, args.drop)]
    if argv_study in ("loss", "all") and getattr(args, "loss_episodes", None):
        parts += ["--loss-episodes", str(args.loss_episodes)]
    return shlex.join(parts)


def run_study(args: argparse.Namespace) -> int:
    import torch

    from swarm.studies.registry import STUDIES

    torch.set_num_threads(args.threads)
    try:
        ctx = _context(args)
    except ValueError as exc:
        print(f"swarm eval {args.study_name}: {exc}", file=sys.stderr)
        return 2
    names = [n for n in STUDIES if not (n == "noise" and args.skip_noise)] \
        if args.study_name == "all" else [args.study_name]
    results, timings = [], {}
    for name in names:
        t0 = time.perf_counter()
        try:
            res = STUDIES[name](ctx)
        except (ValueError, RuntimeError) as exc:  # e.g. too few units, a corrupt cached bank
            print(f"swarm eval {name}: {exc}", file=sys.stderr)
            return 1
        timings[name] = time.perf_counter() - t0
        res.command = res.command or _command(name, args)
        res.payload["seconds"] = round(timings[name], 1)
        results.append(res)
        print(f"\n## {name} ({timings[name]:.0f} s)\n\n{res.markdown}\n", flush=True)
        for f in res.figures:
            print(f"figure: {f}")
    payload = results[0].payload if len(results) == 1 else {r.name: r.payload for r in results}
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2))
        log.info("wrote %s", args.json)
    if args.study_name == "all":
        from swarm.studies.report import write_results

        path = write_results(results, args.results, _command("all", args), timings)
        print(f"wrote {path}")
    return 0
