r"""Our named tracks paired with one other robot's reports of one frame (rules 4 and 5 of
:mod:`swarm.tracking.fleet`).

The pairing is the optimal assignment of the :math:`n` tracks to the :math:`m` reports where
a track or a report may also stay unpaired at cost :math:`\mu` (``miss``): the
:math:`(n + m) \times (m + n)` matrix has the fits :math:`c_{ij}` in the top-left block
(forbidden outside the gates), :math:`\mu` on the diagonals of the two side blocks and zeros
in the bottom-right one. An assignment with the pairs :math:`K` costs
:math:`\sum_{(i,j) \in K} c_{ij} + \mu (n - |K|) + \mu (m - |K|)`, so a pair is worth taking
when :math:`c_{ij} < 2\mu`.

Most frames, every track fits at most one of the robot's reports and every report at most
one track (the workers are apart). Then the pairs are independent and the unique optimum is
each fit below :math:`2\mu`: no assignment to solve. Where a track or a report has two
candidates (same-dressed workers close together), ``scipy.optimize.linear_sum_assignment``
solves the matrix as a whole, which is the point of pairing per robot rather than per track.
"""

from __future__ import annotations

from typing import Generic, TypeVar

import numpy as np
from scipy.optimize import linear_sum_assignment

R = TypeVar("R")
# Cost of a forbidden cell (never chosen while any finite assignment exists).
FORBIDDEN = 1e6


class Pairing(Generic[R]):
    """``fits`` {(track index, report index): cost} (the pairs within the gates, at least
    one); ``pairs`` {own track id: report} is the optimal assignment. A pair is *sure* when
    the best assignment without it costs at least ``margin`` more: computed only for the
    pairs a rule asks about (most frames ask about none), on the full matrix."""

    def __init__(self, fits: dict[tuple[int, int], float], track_ids: list[int],
                 reports: list[R], miss: float, margin: float) -> None:
        self.fits, self.track_ids, self.reports = fits, track_ids, reports
        self.miss, self.margin = miss, margin
        self._cost: np.ndarray | None = None
        self._best: float | None = None
        rows = {i for i, _ in fits}
        cols = {j for _, j in fits}
        if len(rows) == len(cols) == len(fits) and 2.0 * miss not in fits.values():
            # Independent pairs, none on the tie: each is taken iff it beats two misses.
            cells = [ij for ij, c in fits.items() if c < 2.0 * miss]
        else:
            cells, self._best = self._solve(self.cost)
        self._cell = {track_ids[i]: (i, j) for i, j in cells}
        self.pairs = {tid: reports[j] for tid, (_, j) in self._cell.items()}
        self._sure: dict[int, bool] = {}

    @property
    def cost(self) -> np.ndarray:
        """The (tracks + reports) x (reports + tracks) assignment matrix."""
        if self._cost is None:
            n, m = len(self.track_ids), len(self.reports)
            c = np.full((n + m, m + n), FORBIDDEN)
            for (i, j), f in self.fits.items():
                c[i, j] = f
            c[np.arange(n), m + np.arange(n)] = self.miss
            c[n + np.arange(m), np.arange(m)] = self.miss
            c[n:, m:] = 0.0
            self._cost = c
        return self._cost

    def _solve(self, cost: np.ndarray) -> tuple[list[tuple[int, int]], float]:
        """The optimal assignment's (track, report) pairs and its total cost."""
        n, m = len(self.track_ids), len(self.reports)
        rows, cols = linear_sum_assignment(cost)
        cells = [(i, j) for i, j in zip(rows.tolist(), cols.tolist(), strict=True)
                 if i < n and j < m]
        return cells, float(cost[rows, cols].sum())

    def sure(self, track_id: int) -> bool:
        if track_id not in self._sure:
            if self._best is None:
                self._best = self._solve(self.cost)[1]
            alt = self.cost.copy()
            alt[self._cell[track_id]] = FORBIDDEN
            self._sure[track_id] = self._solve(alt)[1] >= self._best + self.margin
        return self._sure[track_id]
