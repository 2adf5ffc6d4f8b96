"""Validators for message fields in memory; every failure is a CodecError.

Message constructors call these, so an invalid message cannot be built and whatever
`decode_*` returns obeys the same rules as what `encode` accepts.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from codec.constants import ID_PATTERN, SCHEMA_VERSION
from codec.errors import fail

F32 = npt.NDArray[np.float32]
I64 = npt.NDArray[np.int64]

_ID = re.compile(ID_PATTERN)
# Ids that matched ID_PATTERN once (a fleet has a few dozen; bounded against a flood of
# distinct names): every message repeats its robot id, the regex need not.
_GOOD_IDS: set[str] = set()
_GOOD_IDS_MAX = 4096


def is_int(value: object) -> bool:
    """True for Python / numpy integers, False for bools."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _is_real(value: object) -> bool:
    return is_int(value) or isinstance(value, float | np.floating)


def _bounds(lo: float | None, hi: float | None) -> str:
    return f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"


def check_version(value: object, where: str) -> int:
    """The schema version: an int equal to SCHEMA_VERSION."""
    if not is_int(value):
        raise fail("schema", where, f"expected int, got {type(value).__name__}")
    if int(value) != SCHEMA_VERSION:
        raise fail("version", where, f"expected schema version {SCHEMA_VERSION}, got {value}")
    return SCHEMA_VERSION


def check_int(value: object, where: str, lo: int, hi: int) -> int:
    """An integer (not bool) in [lo, hi]."""
    if not is_int(value):
        raise fail("schema", where, f"expected int, got {type(value).__name__}")
    out = int(value)
    if not lo <= out <= hi:
        raise fail("range", where, f"expected int in [{lo}, {hi}], got {out}")
    return out


def check_float(
    value: object, where: str, lo: float | None = None, hi: float | None = None
) -> float:
    """A finite real number (int accepted, bool not) in [lo, hi], as a Python float."""
    if not _is_real(value):
        raise fail("schema", where, f"expected float, got {type(value).__name__}")
    out = float(value)
    if not math.isfinite(out):
        raise fail("nonfinite", where, f"expected a finite float, got {out}")
    if (lo is not None and out < lo) or (hi is not None and out > hi):
        raise fail("range", where, f"expected float in {_bounds(lo, hi)}, got {out!r}")
    return out


def check_unit(value: object, where: str) -> float:
    """A finite float in [0, 1]."""
    return check_float(value, where, 0.0, 1.0)


def is_id(value: object) -> bool:
    """True for a str matching ID_PATTERN (what check_id accepts)."""
    if not isinstance(value, str):
        return False
    if value in _GOOD_IDS:
        return True
    if _ID.fullmatch(value) is None:
        return False
    if len(_GOOD_IDS) < _GOOD_IDS_MAX:
        _GOOD_IDS.add(value)
    return True


def check_id(value: object, where: str) -> str:
    """A robot id (or fleet name) matching ID_PATTERN."""
    if not isinstance(value, str):
        raise fail("schema", where, f"expected str, got {type(value).__name__}")
    if not is_id(value):
        raise fail("range", where, f"expected an id matching {ID_PATTERN}, got {value!r}")
    return value


def check_f32(
    value: object,
    where: str,
    shape: tuple[int, ...],
    lo: float | None = None,
    hi: float | None = None,
) -> F32:
    """A finite float32 array of exactly `shape` with values in [lo, hi] (an owned copy)."""
    try:
        src = np.asarray(value)
    except (ValueError, TypeError) as err:
        raise fail("schema", where, f"expected a float array, got {type(value).__name__}") from err
    if src.dtype.kind not in "fiu":
        raise fail("schema", where, f"expected a float array, got dtype {src.dtype}")
    if src.size == 0 and math.prod(shape) == 0:
        src = src.reshape(shape)  # an empty list stands for an empty (0, k) array
    if src.shape != shape:
        raise fail("size", where, f"expected shape {shape}, got {src.shape}")
    if src.dtype == np.float32:  # off the wire: nothing to overflow in the cast
        out = np.array(src, order="C", copy=True)
    else:
        with np.errstate(over="ignore", invalid="ignore"):
            out = np.array(src, dtype=np.float32, order="C", copy=True)
    if out.size <= _FEW and _few_fine(out, lo, hi):
        return out
    finite = np.isfinite(out)
    if not finite.all():
        idx = _first(~finite)
        raise fail("nonfinite", where, f"expected finite values, got {out[idx]} at {idx}")
    if out.size and ((lo is not None and out.min() < lo) or (hi is not None and out.max() > hi)):
        bad = np.zeros(shape, dtype=bool)
        if lo is not None:
            bad |= out < lo
        if hi is not None:
            bad |= out > hi
        idx = _first(bad)
        raise fail("range", where, f"expected values in {_bounds(lo, hi)}, got {out[idx]} at {idx}")
    return out


# Up to this many values, a plain pass over them costs less than numpy's reductions (each a
# microsecond or more per call, whatever the size): a seen message's fields are a few values.
_FEW = 64


def _few_fine(out: F32, lo: float | None, hi: float | None) -> bool:
    """All values finite and within [lo, hi]; False sends check_f32 to the numpy checks,
    which name the first bad value."""
    vals = out.ravel().tolist()
    if not all(map(math.isfinite, vals)):
        return False
    if vals and lo is not None and min(vals) < lo:
        return False
    return not (vals and hi is not None and max(vals) > hi)


def check_i64(
    value: object,
    where: str,
    lo: int,
    hi: int,
    *,
    length: int | None = None,
    max_len: int | None = None,
) -> I64:
    """A 1-d int64 array (from a sequence of ints or an integer array) with values in [lo, hi]."""
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            raise fail("size", where, f"expected a 1-d int array, got shape {value.shape}")
        if value.dtype.kind not in "iu" and value.size:
            raise fail("schema", where, f"expected an int array, got dtype {value.dtype}")
        items: Sequence[object] = value.tolist()
    elif isinstance(value, list | tuple):
        items = value
    else:
        raise fail("schema", where, f"expected a sequence of ints, got {type(value).__name__}")
    n = len(items)
    if length is not None and n != length:
        raise fail("size", where, f"expected {length} ints, got {n}")
    if max_len is not None and n > max_len:
        raise fail("size", where, f"expected at most {max_len} ints, got {n}")
    # Plain ints in range (what the wire and int arrays give): one pass, no per-item call.
    # Anything else takes the item by item check, which names the first bad one.
    if all(type(x) is int and lo <= x <= hi for x in items):
        return np.array(items, dtype=np.int64)
    for i, item in enumerate(items):
        check_int(item, f"{where}[{i}]", lo, hi)
    return np.array([int(x) for x in items], dtype=np.int64)


def _first(mask: npt.NDArray[np.bool_]) -> tuple[int, ...] | int:
    idx = tuple(int(i) for i in np.argwhere(mask)[0])
    return idx[0] if len(idx) == 1 else idx
