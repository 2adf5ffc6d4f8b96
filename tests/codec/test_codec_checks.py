"""The field validators' fast paths (small arrays checked in Python, plain int lists in one
pass, remembered ids) accept and reject exactly what the plain rules do, with the same
reason."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from codec import CodecError
from codec.check import _FEW, _GOOD_IDS, check_f32, check_i64, check_id

SPECIAL = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1.0, -1.0, 1e30, -1e30, 0.5]


def plain_f32_reason(arr: np.ndarray, lo: float | None, hi: float | None) -> str | None:
    """The rule written out: finite first, then the bounds."""
    a = arr.astype(np.float32)
    if not np.isfinite(a).all():
        return "nonfinite"
    if a.size and ((lo is not None and a.min() < lo) or (hi is not None and a.max() > hi)):
        return "range"
    return None


def reason_of(fn, *args, **kw) -> str | None:
    try:
        fn(*args, **kw)
    except CodecError as exc:
        return exc.reason
    return None


@settings(max_examples=400, deadline=None)
@given(size=st.sampled_from([0, 1, 3, 4, _FEW, _FEW + 1, 96]),
       values=st.lists(st.sampled_from(SPECIAL) | st.floats(-2, 2), min_size=96, max_size=96),
       bounds=st.sampled_from([(None, None), (0.0, 1.0), (0.0, None), (None, 1.0)]))
def test_f32_fast_path_agrees_with_the_plain_rule(size, values, bounds):
    lo, hi = bounds
    arr = np.array(values[:size], dtype=np.float64)
    want = plain_f32_reason(arr, lo, hi)
    assert reason_of(check_f32, arr, "x", (size,), lo, hi) == want
    assert reason_of(check_f32, arr.astype(np.float32), "x", (size,), lo, hi) == want


def test_f32_small_arrays_still_name_the_bad_value():
    with pytest.raises(CodecError, match=r"got nan at 2"):
        check_f32(np.array([0.1, 0.2, np.nan], np.float32), "p", (3,), 0.0, 1.0)
    with pytest.raises(CodecError, match=r"got 1\.5 at 1"):
        check_f32([0.1, 1.5], "p", (2,), 0.0, 1.0)


@pytest.mark.parametrize("items, reason", [
    ([0, 5, 9], None), ([], None), ([0, 10], "range"), ([-1], "range"),
    ([True, 1], "schema"), ([1.0], "schema"), ([np.int64(3)], None), ([np.int64(11)], "range"),
])
def test_i64_one_pass_for_plain_ints_same_verdict(items, reason):
    assert reason_of(check_i64, items, "h", 0, 9) == reason
    if reason is None:
        out = check_i64(items, "h", 0, 9)
        assert out.dtype == np.int64 and out.tolist() == [int(x) for x in items]


def test_an_id_is_remembered_only_once_it_matched():
    check_id("r7", "robot")
    assert "r7" in _GOOD_IDS
    for bad in ("r 7", "", "x" * 200):
        with pytest.raises(CodecError):
            check_id(bad, "robot")
        assert bad not in _GOOD_IDS
        with pytest.raises(CodecError):  # and a second time too
            check_id(bad, "robot")
