"""``swarm train``: train the model bank on data set roots or on freshly simulated episodes.

With ``--data DIR ...`` the train/val splits of each root are used (and test for the report).
Without it, ``--episodes E --robots N --seed K`` generates E episodes per scenario (1, 2, 3 by
default) with ``sim_bridge.dataset.generate_dataset``; this module is the only place of the
training path that touches the simulator (swarm/ never imports it).
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time
from pathlib import Path
from typing import Any

from swarm.seeds import augment_rng, derived_seed

log = logging.getLogger("swarm.train")

DEFAULT_OUT = "swarm/weights/default.pt"
DEFAULT_EPISODES = 60


def add_world_args(p: argparse.ArgumentParser, episodes: int) -> None:
    p.add_argument("--episodes", type=int, default=episodes, help="episodes per scenario")
    p.add_argument("--robots", type=int, default=4, help="robots per episode")
    p.add_argument("--humans", type=int, default=1, help="humans per episode")
    p.add_argument("--seed", type=int, default=0, help="seed of data, training and draws")
    p.add_argument("--scenarios", type=int, nargs="+", default=[1, 2, 3], choices=[1, 2, 3])
    p.add_argument("--threads", type=int, default=2, help="torch threads")


def world_spec(args: argparse.Namespace, scenario: int) -> Any:
    """The simulator's episode spec for one scenario (robots, humans from the arguments)."""
    from sim_bridge.episodes import EpisodeSpec

    return EpisodeSpec(scenario=scenario, robots=args.robots, humans=args.humans)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("train", help="train the model bank (GCN, GRUs, baselines)",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=DEFAULT_OUT, help="where to write the bank")
    p.add_argument("--data", nargs="+", default=None, metavar="DIR",
                   help="data set roots with train/val[/test] splits (instead of generating)")
    add_world_args(p, DEFAULT_EPISODES)
    p.add_argument("--cache", default=None, metavar="DIR",
                   help="keep generated episodes here (default: a temporary directory)")
    p.add_argument("--n-max", type=int, default=4, help="largest robot count with a model")
    p.add_argument("--window-s", type=float, default=2.0)
    p.add_argument("--frames", type=int, default=10)
    p.add_argument("--horizon-frames", type=int, default=10)
    p.add_argument("--gru-hidden", type=int, default=None, help="GRU state size")
    p.add_argument("--extractor", default=None,
                   help="node feature extractor registered in swarm.features")
    p.add_argument("--budget-s", type=float, default=None,
                   help="wall-clock cap of all training stages together (default: none; "
                        "a cap makes the result depend on the machine's load)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes for the simulator and the graph building")
    p.add_argument("--vary-appearance", action="store_true",
                   help="give every training worker a random clothing colour (default: the "
                        "simulator's palette; measured: varying costs about 1 point and "
                        "the palette-trained bank loses nothing on unseen colours, "
                        "docs/models.md)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def generate(root: Path, args: argparse.Namespace) -> list[Path]:
    """Generate one data set per scenario under ``root``; returns the roots."""
    from sim_bridge.dataset import generate_dataset

    roots = []
    for s in args.scenarios:
        out = root / f"scenario{s}"
        t0 = time.perf_counter()
        generate_dataset(out, world_spec(args, s), episodes=args.episodes,
                         seed=derived_seed(args.seed, s, "train"), workers=args.workers,
                         progress=not getattr(args, "no_progress", False))
        log.info("scenario %d: %d episodes in %.0f s", s, args.episodes,
                 time.perf_counter() - t0)
        roots.append(out)
    return roots


def load_roots(roots: list[Path]) -> dict[str, list[Any]]:
    from swarm.data.episode import SPLITS, load_split

    return {split: [ep for r in roots for ep in load_split(r, split)] for split in SPLITS}


def run(args: argparse.Namespace) -> int:
    import torch

    from swarm.bank_arrays import arrays_path
    from swarm.bundle import BANK_VERSION
    from swarm.config import BankConfig
    from swarm.evaluate import evaluate
    from swarm.train import TrainConfig, train_bank

    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="swarm-train-") as tmp:
        if args.data:
            roots = [Path(d) for d in args.data]
            desc = f"data sets {', '.join(str(r) for r in roots)}"
        else:
            root = Path(args.cache) if args.cache else Path(tmp)
            roots = generate(root, args)
            desc = (f"sim_bridge scenarios {args.scenarios}, {args.episodes} episodes each, "
                    f"{args.robots} robots, {args.humans} humans, seed {args.seed}")
        data = load_roots(roots)
    if args.vary_appearance:
        from swarm.data.appearance import recolour

        rng = augment_rng(args.seed)
        for split in ("train", "val"):
            data[split] = [recolour(ep, rng) for ep in data[split]]
        desc += ", clothing colours varied"
    t_data = time.perf_counter() - t0
    log.info("data: %s (%d train, %d val, %d test episodes, %.0f s)", desc,
             len(data["train"]), len(data["val"]), len(data["test"]), t_data)
    extra: dict[str, Any] = {}
    if args.gru_hidden:
        extra["gru_hidden_dim"] = args.gru_hidden
    if args.extractor:
        from swarm.extractors import get_extractor

        extra["extractor"] = args.extractor
        extra["feat_dim"] = get_extractor(args.extractor).dim
    config = BankConfig(n_max=args.n_max, window_s=args.window_s, frames=args.frames,
                        horizon_frames=args.horizon_frames, **extra)
    tcfg: dict[str, Any] = {"seed": args.seed, "progress": not args.no_progress}
    if args.budget_s is not None:
        tcfg["budget_s"] = args.budget_s
    meta = {"version": BANK_VERSION, "data": desc, "data_s": round(t_data, 1)}
    bank = train_bank(data["train"], data["val"], config, TrainConfig(**tcfg), meta,
                      workers=args.workers)
    metrics: dict[str, Any] = {}
    for s in sorted({int(ep.meta.get("scenario", 0)) for ep in data["test"]}):
        eps = [ep for ep in data["test"] if int(ep.meta.get("scenario", 0)) == s]
        metrics[f"scenario{s}"] = {k: round(float(v), 4) for k, v in evaluate(bank, eps).items()}
    bank.meta["test_metrics"] = metrics
    bank.meta["total_s"] = round(time.perf_counter() - t0, 1)
    bank.save(args.out)
    # The arrays a peer loads without torch, beside the .pt (swarm/bank_arrays.py).
    arrays = arrays_path(Path(args.out))
    bank.to_arrays().save(arrays)
    print(f"trained in {bank.meta['total_s']:.0f} s -> {args.out} (+ {arrays.name})")
    for name, m in metrics.items():
        print(f"{name}: " + ", ".join(f"{k} {v:.3f}" for k, v in m.items()
                                       if isinstance(v, float)))
    return 0
