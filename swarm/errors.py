"""Errors about what the user gave (a file, a flag), as opposed to bugs.

Light on purpose (no torch, no numpy): the ``swarm`` command catches :class:`InputError` at
the top and prints its message as one line, exit status 2 (swarm_cli/errors.py).
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input from the user; the message names the file or flag and what is wrong."""
