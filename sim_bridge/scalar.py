"""Arithmetic on one number without NumPy's per-call overhead (the simulator's inner loops
call these a hundred thousand times a minute)."""

from __future__ import annotations


def clip(x: float, lo: float, hi: float) -> float:
    """``float(np.clip(x, lo, hi))`` of one number (finite bounds), bit for bit, NaN and
    signed zeros included: like NumPy, x itself unless it lies beyond a bound (a tie keeps
    x), NaN passes through. ~0.2 µs instead of ~3 µs."""
    return float(min(max(x, lo), hi))
