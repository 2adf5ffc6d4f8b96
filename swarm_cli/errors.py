"""Bad local input (flags, files, the terminal): one line on stderr naming it, exit status 2.

Every ``swarm`` command reports what the user can fix (a missing ``--config`` file, a
``--weights`` file that is no model bank, a busy ``--listen`` port, a negative ``--lease-ms``,
an unwritable ``--json`` path, stdout on a full disk) the same way: ``swarm <command>: <what>``
on one line, exit status 2, never a traceback.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

USAGE = 2


def usage_error(command: str, text: str) -> int:
    """Print the one line and return the exit status."""
    print(f"swarm {command}: {text}", file=sys.stderr, flush=True)
    return USAGE


def check_output_dir(flag: str, path: Path) -> None:
    """``path`` is (or can be made) a writable directory; ValueError naming ``flag`` if not.
    Creates it, so that a run does not find out at its end."""
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} {path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{flag} {path}: cannot create it: {exc.strerror or exc}") from exc
    if not os.access(path, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path}: not writable")


def check_output_file(flag: str, path: Path) -> None:
    """``path`` can be written (its directory made if need be); ValueError naming ``flag``."""
    if path.is_dir():
        raise ValueError(f"{flag} {path}: is a directory")
    check_output_dir(flag, path.parent if str(path.parent) else Path("."))
    if path.exists() and not os.access(path, os.W_OK):
        raise ValueError(f"{flag} {path}: not writable")
