"""What every message dataclass shares: array-aware equality and the common header check."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from codec.check import check_float, check_id, check_int, check_version
from codec.constants import MAX_FRAME


def values_equal(a: object, b: object) -> bool:
    """Exact equality that understands numpy arrays (dtype, shape, values) and containers."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and bool(np.array_equal(a, b))
        )
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(values_equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list) and isinstance(b, tuple | list):
        return len(a) == len(b) and all(values_equal(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


class WireValue:
    """Base of the frozen message dataclasses: field-wise equality, not hashable."""

    __slots__ = ()

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            values_equal(getattr(self, f.name), getattr(other, f.name))
            for f in dataclasses.fields(self)  # type: ignore[arg-type]
        )

    __hash__ = None  # type: ignore[assignment]

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)


class WireMessage(WireValue):
    """A top-level message: has KIND, the common header and `to_wire()`."""

    __slots__ = ()
    KIND: ClassVar[str]

    def _check_header(self) -> None:
        """Validate and normalise v, robot, frame, ts (present on every message)."""
        w, m = self.KIND, self._fields()
        self._set("v", check_version(m.v, f"{w}.v"))
        self._set("robot", check_id(m.robot, f"{w}.robot"))
        self._set("frame", check_int(m.frame, f"{w}.frame", 0, MAX_FRAME))
        self._set("ts", check_float(m.ts, f"{w}.ts", 0.0))

    def _fields(self) -> Any:
        return self

    def header(self) -> dict[str, Any]:
        """The common wire fields v, robot, frame, ts."""
        m = self._fields()
        return {"v": m.v, "robot": m.robot, "frame": m.frame, "ts": m.ts}

    def to_wire(self) -> dict[str, Any]:
        """The msgpack map of this message (field order fixed, header first)."""
        raise NotImplementedError
