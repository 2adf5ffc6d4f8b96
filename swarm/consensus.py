r"""Weighted-vote consensus, run locally by every robot on the votes it has received.

Each of the n votes j carries a predicted action :math:`p_j`, a visibility ratio :math:`v_j`
and a confidence :math:`c_j`. With more than one vote the visibilities and confidences are
normalised to sum to one, :math:`\tilde v_j = v_j / \sum_k v_k`,
:math:`\tilde c_j = c_j / \sum_k c_k` (a zero sum gives the uniform :math:`1/n`); a single vote
keeps its raw values. Then

.. math::
    w(a) = \sum_{j : p_j = a} w_v \tilde v_j + w_c \tilde c_j, \qquad
    p^* = \arg\max_a w(a).

Ties (equal :math:`w` up to 1e-9) go to the tied action backed by the single most confident
vote; if that still ties, to the lowest action id. The result does not depend on the order of
the votes.

Default weights :math:`w_v = 0.4`, :math:`w_c = 0.6`: the paper measured a stronger rank
correlation of accuracy with confidence (0.71) than with visibility (0.53), and visibility
rewards far-away robots that see the whole hall but cannot tell close stations apart.

No votes is an error (:class:`NoVotesError`): a robot with nothing to go on has no decision,
and callers must say so rather than get a default action.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from swarm.classes import NUM_ACTIONS

DEFAULT_W_V = 0.4
DEFAULT_W_C = 0.6
_TIE_EPS = 1e-9


class Ballot(Protocol):
    """Anything with a predicted action, a confidence and a visibility (e.g. runtime.Vote)."""

    @property
    def pred(self) -> int: ...
    @property
    def conf(self) -> float: ...
    @property
    def vis(self) -> float: ...


@dataclass(frozen=True)
class SimpleVote:
    """A bare ballot: predicted action, confidence in [0, 1], visibility in [0, 1]."""

    pred: int
    conf: float
    vis: float


@dataclass(frozen=True)
class ConsensusResult:
    """pred: the consensus action; n: number of votes; weights (4,) float64: w(a)."""

    pred: int
    n: int
    weights: np.ndarray


class NoVotesError(ValueError):
    """consensus() was called with no votes."""


def _normalise(x: np.ndarray) -> np.ndarray:
    s = float(x.sum())
    return x / s if s > 0 else np.full_like(x, 1.0 / len(x))


def consensus(votes: Iterable[Ballot], w_v: float = DEFAULT_W_V, w_c: float = DEFAULT_W_C,
              num_actions: int = NUM_ACTIONS) -> ConsensusResult:
    """The weighted-vote consensus of ``votes`` (see the module docstring).

    Raises NoVotesError on an empty iterable and ValueError on an action outside
    [0, num_actions) or a negative or non-finite confidence or visibility.
    """
    votes = list(votes)
    if not votes:
        raise NoVotesError("consensus needs at least one vote")
    p = np.empty(len(votes), dtype=np.int64)
    v = np.empty(len(votes), dtype=np.float64)
    c = np.empty(len(votes), dtype=np.float64)
    for j, b in enumerate(votes):
        p[j], v[j], c[j] = int(b.pred), float(b.vis), float(b.conf)
        if not 0 <= p[j] < num_actions:
            raise ValueError(f"vote {j}: action {p[j]} outside [0, {num_actions})")
        if not (math.isfinite(v[j]) and math.isfinite(c[j]) and v[j] >= 0 and c[j] >= 0):
            raise ValueError(f"vote {j}: visibility {v[j]} / confidence {c[j]} invalid")
    n = len(votes)
    if n > 1:
        v, c = _normalise(v), _normalise(c)
    weights = np.zeros(num_actions, dtype=np.float64)
    np.add.at(weights, p, w_v * v + w_c * c)
    tied = np.flatnonzero(weights >= weights.max() - _TIE_EPS)
    if len(tied) == 1:
        return ConsensusResult(int(tied[0]), n, weights)
    best_conf = np.array([c[p == a].max() if np.any(p == a) else -1.0 for a in tied])
    top = tied[best_conf >= best_conf.max() - _TIE_EPS]
    return ConsensusResult(int(top.min()), n, weights)
