"""``swarm bank export IN.pt OUT.npz``: a model bank's weights as NumPy arrays for the peers.

A robot peer reads the ``.npz`` (``np.load(allow_pickle=False)``) and never imports torch; see
swarm/bank_arrays.py. ``swarm train`` writes one beside its ``.pt``; this makes it for a bank
trained before, or elsewhere.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

log = logging.getLogger("swarm.bank")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("bank", help="model bank files (export for torch-free peers)",
                              description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="bank_command", required=True, metavar="ACTION")
    e = sub.add_parser("export", help="write a .pt bank's weights as a torch-free .npz")
    e.add_argument("src", metavar="IN.pt", help="a model bank written by swarm train")
    e.add_argument("dst", metavar="OUT.npz", help="where to write the arrays (ends in .npz)")
    e.set_defaults(func=run_export)


def run_export(args: argparse.Namespace) -> int:
    from swarm.bank_arrays import ArrayBank, BankError
    from swarm.bundle import ModelBank

    dst = Path(args.dst)
    if dst.suffix != ".npz":
        raise BankError(f"{dst}: the arrays file must end in .npz (peers pick it by suffix)")
    bank = ModelBank.load(args.src)
    bank.to_arrays().save(dst)
    ArrayBank.load(dst)  # read back as a peer will: a file that does not load is no export
    print(f"{args.src} -> {dst} ({dst.stat().st_size / 1e6:.2f} MB, "
          f"{len(bank.arrays())} arrays)")
    return 0
