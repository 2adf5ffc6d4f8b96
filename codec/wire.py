"""msgpack in and out: size limits, strict unpacking and typed access to map fields.

The readers here check only the msgpack type (and bin lengths); values are checked by the
message constructors (codec.check), so both directions share one set of rules.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any, TypeVar

import msgpack
import numpy as np

from codec.check import F32, check_version
from codec.constants import MAX_PAYLOAD_BYTES
from codec.errors import CodecError, fail

logger = logging.getLogger(__name__)

T = TypeVar("T")

_UNPACK_LIMITS = {
    "max_bin_len": MAX_PAYLOAD_BYTES,
    "max_str_len": 4096,
    "max_array_len": 4096,
    "max_map_len": 256,
    "max_ext_len": 0,
}


class _DuplicateKeyError(Exception):
    def __init__(self, key: object) -> None:
        super().__init__(key)
        self.key = key


def _pairs_to_dict(pairs: list[tuple[Any, Any]]) -> dict[Any, Any]:
    out: dict[Any, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKeyError(key)
        out[key] = value
    return out


def pack(obj: dict[str, Any], kind: str) -> bytes:
    """msgpack bytes of one message map (bin type for bytes); refuses > MAX_PAYLOAD_BYTES."""
    data = msgpack.packb(obj, use_bin_type=True)
    if len(data) > MAX_PAYLOAD_BYTES:
        raise fail("size", kind, f"expected at most {MAX_PAYLOAD_BYTES} bytes, got {len(data)}")
    return data


def unpack(payload: object, kind: str) -> dict[Any, Any]:
    """The top-level map of a payload, strictly unpacked."""
    if not isinstance(payload, bytes | bytearray | memoryview):
        raise fail("undecodable", kind, f"expected bytes, got {type(payload).__name__}")
    size = memoryview(payload).nbytes
    if size > MAX_PAYLOAD_BYTES:
        raise fail("size", kind, f"expected at most {MAX_PAYLOAD_BYTES} bytes, got {size}")
    try:
        obj = msgpack.unpackb(
            payload,
            raw=False,
            strict_map_key=True,
            object_pairs_hook=_pairs_to_dict,
            **_UNPACK_LIMITS,
        )
    except _DuplicateKeyError as err:
        raise fail("schema", kind, f"duplicate map key {err.key!r}") from None
    except Exception as err:  # msgpack raises ValueError, TypeError, its own classes...
        detail = str(err) or type(err).__name__
        raise fail("undecodable", kind, f"not a valid msgpack object ({detail})") from None
    if not isinstance(obj, dict):
        raise fail("schema", kind, f"expected a msgpack map at top level, got {wire_type(obj)}")
    return obj


def decode_with(kind: str, payload: object, from_map: Callable[[dict[Any, Any]], T]) -> T:
    """unpack + from_map, with a net that turns any non-CodecError into a CodecError."""
    m = unpack(payload, kind)
    try:
        return from_map(m)
    except CodecError:
        raise
    except Exception as err:  # a codec bug: never let it escape as anything else
        logger.exception("internal error while validating a %s payload", kind)
        raise fail("schema", kind, f"internal validation error ({type(err).__name__})") from err


def wire_type(value: object) -> str:
    """The msgpack type name of an unpacked value, for error messages."""
    names = {
        bool: "bool",
        int: "int",
        float: "float",
        str: "str",
        bytes: "bin",
        list: "array",
        dict: "map",
        type(None): "nil",
    }
    return names.get(type(value), type(value).__name__)


def expect_keys(m: dict[Any, Any], where: str, keys: tuple[str, ...]) -> None:
    """Exactly `keys` present. Checked after the version (see check_version)."""
    missing = [k for k in keys if k not in m]
    if missing:
        raise fail("schema", where, f"missing key(s) {missing}")
    unknown = [k for k in m if k not in keys]
    if unknown:
        raise fail("schema", where, f"unknown key(s) {unknown}")


def get_version(m: dict[Any, Any], where: str) -> object:
    """Raw `v`, which must be present; the value is checked first by the constructor."""
    if "v" not in m:
        raise fail("schema", f"{where}.v", "missing key")
    return m["v"]


def get_int(m: dict[Any, Any], key: str, where: str) -> int:
    """A msgpack int (bool is not an int)."""
    value = m[key]
    if type(value) is not int:
        raise fail("schema", f"{where}.{key}", f"expected int, got {wire_type(value)}")
    return value


def get_float(m: dict[Any, Any], key: str, where: str) -> float:
    """A msgpack float or int (ints are accepted for float fields)."""
    value = m[key]
    if type(value) is not float and type(value) is not int:
        raise fail("schema", f"{where}.{key}", f"expected float, got {wire_type(value)}")
    return float(value)


def get_str(m: dict[Any, Any], key: str, where: str) -> str:
    """A msgpack str."""
    value = m[key]
    if type(value) is not str:
        raise fail("schema", f"{where}.{key}", f"expected str, got {wire_type(value)}")
    return value


def get_array(m: dict[Any, Any], key: str, where: str, max_len: int) -> list[Any]:
    """A msgpack array of at most max_len items (reason "size" beyond)."""
    value = m[key]
    if type(value) is not list:
        raise fail("schema", f"{where}.{key}", f"expected array, got {wire_type(value)}")
    if len(value) > max_len:
        raise fail("size", f"{where}.{key}", f"expected at most {max_len} items, got {len(value)}")
    return value


def get_int_array(m: dict[Any, Any], key: str, where: str, max_len: int) -> list[int]:
    """An array whose items are all msgpack ints (values are range-checked later)."""
    items = get_array(m, key, where, max_len)
    for i, item in enumerate(items):
        if type(item) is not int:
            raise fail("schema", f"{where}.{key}[{i}]", f"expected int, got {wire_type(item)}")
    return items


def as_map(value: object, where: str) -> dict[Any, Any]:
    """A nested msgpack map."""
    if type(value) is not dict:
        raise fail("schema", where, f"expected map, got {wire_type(value)}")
    return value


def get_f32(m: dict[Any, Any], key: str, where: str, shape: tuple[int, ...]) -> F32:
    """A little-endian float32 bin holding exactly prod(shape) values, as an owned array."""
    value = m[key]
    if type(value) is not bytes:
        raise fail("schema", f"{where}.{key}", f"expected bin, got {wire_type(value)}")
    count = math.prod(shape)
    if len(value) != 4 * count:
        raise fail(
            "size",
            f"{where}.{key}",
            f"expected {4 * count} bytes ({count} float32, shape {shape}), got {len(value)}",
        )
    return np.frombuffer(value, dtype="<f4").astype(np.float32).reshape(shape)


def f32_bin(arr: F32) -> bytes:
    """Bytes of a float array as little-endian float32, row-major."""
    return np.ascontiguousarray(arr, dtype="<f4").tobytes()


def open_message(m: dict[Any, Any], where: str, keys: tuple[str, ...]) -> None:
    """Check `v` first (so a newer version is reported as such), then the exact key set."""
    check_version(get_version(m, where), f"{where}.v")
    expect_keys(m, where, keys)
