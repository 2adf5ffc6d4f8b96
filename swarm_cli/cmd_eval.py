"""``swarm eval``: accuracy of the model bank on fresh simulated episodes, beside the paper's.

``swarm eval scenarios`` prints the paper's Table 1 layout for scenarios 1, 2, 3 and writes
``{"rows": [{"scenario": s, "gnn": ..., ...}]}`` (fractions) with ``--json``.
``swarm eval baselines`` prints the scenario-3 model comparison (GNN, ego, collective, CVM,
1D-CNN, collective + consensus).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from pathlib import Path
from typing import Any

from swarm_cli.cmd_train import add_world_args, derived_seed, world_spec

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
        q.set_defaults(func=run_scenarios if name == "scenarios" else run_baselines)
    from swarm_cli.cmd_studies import register_studies

    register_studies(sub)


def _pct(x: float) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}"


def evaluate_scenarios(args: argparse.Namespace) -> list[dict[str, Any]]:
    import torch

    from sim_bridge.dataset import generate_episodes
    from swarm.bundle import ModelBank
    from swarm.evaluate import evaluate

    torch.set_num_threads(args.threads)
    bank = ModelBank.load(args.weights)
    rows = []
    for s in args.scenarios:
        t0 = time.perf_counter()
        eps = generate_episodes(world_spec(args, s), args.episodes,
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


def _write(args: argparse.Namespace, payload: dict[str, Any]) -> None:
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2))
        log.info("wrote %s", args.json)


def run_scenarios(args: argparse.Namespace) -> int:
    from swarm import paper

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
                  "robots": args.robots, "humans": args.humans})
    return 0


def run_baselines(args: argparse.Namespace) -> int:
    from swarm import paper

    rows = evaluate_scenarios(args)
    for row in rows:
        print(f"Scenario {row['scenario']}, accuracy at frame t (%); {args.episodes} episodes, "
              f"{args.robots} robots, seed {args.seed}")
        print("| # | Model | Ours | Paper |")
        print("|---|---|---|---|")
        for i, (name, key, ref) in enumerate(paper.BASELINES, 1):
            print(f"| {i} | {name} | {_pct(row.get(key))} | {ref:.2f} |")
    _write(args, {"rows": rows, "seed": args.seed, "episodes": args.episodes,
                  "robots": args.robots, "humans": args.humans})
    return 0
