"""Property tests: valid messages round-trip exactly; no input makes decode raise anything
but CodecError."""

from __future__ import annotations

from typing import Any

import msgpack
from codec_strategies import FIELDS, MESSAGES, any_msg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from codec import KINDS, REASONS, CodecError, decode, decode_sample, encode, key_of

SETTINGS = settings(max_examples=300, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def decode_or_codec_error(kind: str, payload: bytes) -> None:
    """decode either succeeds (and the result re-encodes) or raises a clean CodecError."""
    try:
        msg = decode(kind, payload)
    except CodecError as err:
        assert err.reason in REASONS
        assert "internal" not in str(err), str(err)
        return
    assert decode(kind, encode(msg)) == msg


@SETTINGS
@given(any_msg)
def test_valid_messages_round_trip_exactly(msg: Any) -> None:
    payload = encode(msg)
    back = decode(msg.KIND, payload)
    assert back == msg
    assert encode(back) == payload
    assert decode_sample(key_of(msg), payload) == msg


@SETTINGS
@given(st.binary(max_size=600))
def test_arbitrary_bytes_only_codec_error(payload: bytes) -> None:
    for kind in KINDS:
        decode_or_codec_error(kind, payload)


_leaves = (
    st.none() | st.booleans() | st.integers(-(2**63), 2**64 - 1) | st.floats()
    | st.text(max_size=8) | st.binary(max_size=16)
)
_values = st.recursive(
    _leaves,
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)


@SETTINGS
@given(_values)
def test_arbitrary_msgpack_only_codec_error(value: object) -> None:
    payload = msgpack.packb(value, use_bin_type=True)
    for kind in KINDS:
        decode_or_codec_error(kind, payload)


@st.composite
def field_replaced(draw: st.DrawFn) -> tuple[str, bytes]:
    """A valid message's map with one field set to an arbitrary msgpack value."""
    kind = draw(st.sampled_from(sorted(MESSAGES)))
    m = msgpack.unpackb(encode(draw(MESSAGES[kind])), raw=False)
    m[draw(st.sampled_from(sorted(FIELDS[kind])))] = draw(_values)
    return kind, msgpack.packb(m, use_bin_type=True)


@SETTINGS
@given(field_replaced())
def test_field_replaced_only_codec_error(case: tuple[str, bytes]) -> None:
    decode_or_codec_error(*case)


@SETTINGS
@given(any_msg, st.data())
def test_corrupted_bytes_only_codec_error(msg: Any, data: st.DataObject) -> None:
    payload = bytearray(encode(msg))
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(payload) - 1))
        payload[i] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(payload)))
    for kind in KINDS:
        decode_or_codec_error(kind, bytes(payload))
        decode_or_codec_error(kind, bytes(payload[:cut]))
