"""The ``swarm`` command: one subcommand per module in this package, registered below.

Each subcommand module exposes ``register(subparsers)`` which adds its parser and sets
``func`` to a callable taking the parsed namespace and returning an exit code.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from peer.logs import silence_stdout
from swarm.errors import InputError
from swarm_cli.errors import usage_error

# Subcommand name -> module in swarm_cli. Imported lazily so that `swarm dataset` does not pay
# for Zenoh and `swarm peer` does not pay for the simulator.
SUBCOMMANDS: dict[str, str] = {
    "dataset": "swarm_cli.cmd_dataset",
    "train": "swarm_cli.cmd_train",
    "eval": "swarm_cli.cmd_eval",
    "bench": "swarm_cli.cmd_bench",
    "peer": "swarm_cli.cmd_peer",
    "sim": "swarm_cli.cmd_sim",
    "demo": "swarm_cli.cmd_demo",
    "watch": "swarm_cli.cmd_watch",
    "plot": "swarm_cli.cmd_plot",
    "fleet": "swarm_cli.cmd_fleet",
    "bank": "swarm_cli.cmd_bank",
    "soak": "swarm_cli.cmd_soak",
    "router": "swarm_cli.cmd_router",
}


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swarm", description="Decentralized multi-robot shared perception on Zenoh.")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    # Only import the module of the chosen subcommand; list the others by name for --help.
    chosen = next((a for a in argv if a in SUBCOMMANDS), None)
    for name, module in SUBCOMMANDS.items():
        if chosen in (None, name):
            try:
                importlib.import_module(module).register(sub)
            except ModuleNotFoundError as exc:
                if exc.name != module:
                    raise
                sub.add_parser(name, help="(not available in this build)")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(argv).parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    if not hasattr(args, "func"):
        print(f"swarm {args.command}: not available in this build", file=sys.stderr)
        return 2
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        silence_stdout()  # the reader went away (| head): nothing more to say
        return 0
    except InputError as exc:  # a file or flag the user gave (e.g. --weights that is no bank)
        return usage_error(args.command, str(exc))
    except (FileNotFoundError, FileExistsError, NotADirectoryError, IsADirectoryError,
            PermissionError) as exc:  # a path the user gave
        return usage_error(args.command, _path_error(exc))
    except OSError as exc:
        if not _stdout_broken():
            raise
        silence_stdout()
        return usage_error(args.command, f"stdout: cannot write: {exc.strerror or exc}")


def _path_error(exc: OSError) -> str:
    if exc.filename is not None and exc.strerror:
        return f"{exc.filename}: {exc.strerror}"
    return str(exc)


def _stdout_broken() -> bool:
    """Whether stdout itself fails (an OSError from elsewhere is not ours to word)."""
    try:
        sys.stdout.write("\n")
        sys.stdout.flush()
    except OSError:
        return True
    return False


if __name__ == "__main__":
    sys.exit(main())
