"""Markdown tables with our figure beside the paper's: ``88.1 (88.5)``."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any


def pct(x: float | None) -> str:
    """A fraction as a percentage with one decimal, ``-`` for None / NaN."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{100 * float(x):.1f}"


def beside(ours: float | None, paper: float | None) -> str:
    """``ours (paper)``: ours a fraction, the paper's a percentage (or None: ours alone)."""
    return pct(ours) if paper is None else f"{pct(ours)} ({paper:g})"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def paired_table(first: str, rows: Sequence[Mapping[str, Any]], key: str,
                 columns: Sequence[tuple[str, str]],
                 paper: Mapping[Any, Mapping[str, float]] | None = None) -> str:
    """One line per row: ``row[key]`` then every (title, field) as ours (paper's).

    ``paper[row[key]][field]`` is the paper's percentage where it reported one.
    """
    paper = paper or {}
    out = []
    for r in rows:
        ref = paper.get(r[key], {})
        out.append([r[key], *(beside(r.get(f), ref.get(f)) for _, f in columns)])
    return markdown_table([first, *(t for t, _ in columns)], out)


def clean(x: Any) -> Any:
    """JSON-ready: NaN -> None, floats rounded to 4 decimals, numpy scalars unwrapped."""
    if hasattr(x, "item") and not isinstance(x, list | dict | str):
        x = x.item()
    if isinstance(x, float):
        return None if math.isnan(x) else round(x, 4)
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [clean(v) for v in x]
    return x
