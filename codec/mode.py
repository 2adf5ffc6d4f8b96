"""Mode names: "ego" (one robot) and "collective-<n>" (n >= 2 robots delivering data)."""

from __future__ import annotations

import re

from codec.constants import MAX_ROBOTS
from codec.errors import fail

EGO = "ego"
_COLLECTIVE = re.compile(r"collective-([1-9][0-9]{0,3})")


def parse_mode(mode: object, where: str = "mode") -> int:
    """Robot count of a mode name: "ego" -> 1, "collective-3" -> 3.

    Only the canonical spelling is accepted (no leading zeros, n in 2..MAX_ROBOTS).
    Raises CodecError (reason "schema" if not a str, "range" otherwise).
    """
    if not isinstance(mode, str):
        raise fail("schema", where, f"expected str, got {type(mode).__name__}")
    if mode == EGO:
        return 1
    match = _COLLECTIVE.fullmatch(mode)
    if match is None or not 2 <= int(match.group(1)) <= MAX_ROBOTS:
        raise fail(
            "range",
            where,
            f"expected 'ego' or 'collective-<n>' with 2 <= n <= {MAX_ROBOTS}, got {mode!r}",
        )
    return int(match.group(1))


def mode_name(n: int) -> str:
    """Mode name for n robots: 1 -> "ego", n >= 2 -> "collective-<n>"."""
    if not isinstance(n, int) or isinstance(n, bool):
        raise fail("schema", "mode", f"expected int robot count, got {type(n).__name__}")
    if not 1 <= n <= MAX_ROBOTS:
        raise fail("range", "mode", f"expected robot count in [1, {MAX_ROBOTS}], got {n}")
    return EGO if n == 1 else f"collective-{n}"
