"""The one exception the codec raises on bad input, and its fixed set of reasons."""

from __future__ import annotations

from typing import Literal, get_args

Reason = Literal[
    "undecodable",  # not msgpack at all, trailing bytes, non-string map keys, ext types
    "version",  # `v` is an int but not SCHEMA_VERSION
    "schema",  # not a map, missing / unknown / duplicate keys, wrong msgpack type
    "size",  # payload too large, wrong array or bin length, too many entries
    "range",  # a value outside its allowed range or set (ids, labels, modes, probabilities)
    "nonfinite",  # NaN or +-inf in a float or a float array
    "key",  # a key expression that is not part of the contract
    "mismatch",  # payload robot / human differs from the key it arrived on
]
REASONS: frozenset[str] = frozenset(get_args(Reason))


class CodecError(ValueError):
    """Bad wire input or an invalid message.

    Attributes:
        reason: one of REASONS, meant for rejection counters.
        message: what was wrong, naming the field and expected vs got (also ``str(err)``).
        field: dotted path of the offending field (``"frame.box"``), or None.
    """

    def __init__(self, reason: Reason, message: str, field: str | None = None) -> None:
        if reason not in REASONS:
            raise ValueError(f"unknown CodecError reason {reason!r}")
        super().__init__(reason, message, field)
        self.reason: Reason = reason
        self.message = message
        self.field = field

    def __str__(self) -> str:
        return self.message

    def relocated(self, old_prefix: str, new_prefix: str) -> CodecError:
        """The same error with a field path prefix rewritten (to add a list index)."""
        f = self.field
        if f is None or not (f == old_prefix or f.startswith((old_prefix + ".", old_prefix + "["))):
            return self
        field = new_prefix + self.field[len(old_prefix) :]
        message = self.message.replace(self.field, field, 1)
        return CodecError(self.reason, message, field)


def fail(reason: Reason, where: str, text: str) -> CodecError:
    """Build (not raise) a CodecError about field `where`."""
    return CodecError(reason, f"{where}: {text}", where)
