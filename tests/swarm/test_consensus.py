import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from swarm.consensus import NoVotesError, SimpleVote, consensus

votes_st = st.lists(
    st.builds(SimpleVote, st.integers(0, 3), st.floats(0.0, 1.0), st.floats(0.0, 1.0)),
    min_size=1, max_size=8)


@given(votes_st, st.randoms())
def test_order_does_not_matter(votes, rnd):
    shuffled = list(votes)
    rnd.shuffle(shuffled)
    a, b = consensus(votes), consensus(shuffled)
    assert a.pred == b.pred and a.n == b.n == len(votes)
    np.testing.assert_allclose(a.weights, b.weights, atol=1e-12)


@given(st.integers(0, 3), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_single_vote_passes_through(pred, conf, vis):
    r = consensus([SimpleVote(pred, conf, vis)])
    assert r.pred == pred and r.n == 1
    assert r.weights[pred] == pytest.approx(0.4 * vis + 0.6 * conf)  # raw, not normalised


@given(st.integers(0, 3), st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=1,
                                   max_size=6))
def test_unanimity_wins(pred, cv):
    assert consensus([SimpleVote(pred, c, v) for c, v in cv]).pred == pred


def test_hand_example():
    votes = [SimpleVote(2, 0.9, 0.2), SimpleVote(3, 0.6, 0.5), SimpleVote(3, 0.5, 0.3)]
    r = consensus(votes, w_v=0.4, w_c=0.6)
    # v -> (0.2, 0.5, 0.3), c -> (0.45, 0.3, 0.25)
    assert r.weights[2] == pytest.approx(0.4 * 0.2 + 0.6 * 0.45)
    assert r.weights[3] == pytest.approx(0.4 * 0.8 + 0.6 * 0.55)
    assert r.pred == 3 and r.n == 3
    assert consensus(votes, w_v=0.0, w_c=1.0).pred == 3  # 0.55 against 0.45
    # Confidence alone: a confident robot outweighs an unsure one.
    assert consensus([SimpleVote(2, 0.9, 0.2), SimpleVote(3, 0.3, 0.2)], 0.0, 1.0).pred == 2


def test_tie_goes_to_most_confident_vote_then_lowest_id():
    # Equal weights: action 3 is backed by the single most confident vote.
    votes = [SimpleVote(1, 0.5, 0.5), SimpleVote(1, 0.5, 0.5), SimpleVote(3, 1.0, 1.0)]
    r = consensus(votes)
    assert r.weights[1] == pytest.approx(r.weights[3])
    assert r.pred == 3
    assert consensus([SimpleVote(3, 0.5, 0.5), SimpleVote(1, 0.5, 0.5)]).pred == 1


def test_zero_sums_are_guarded():
    r = consensus([SimpleVote(0, 0.0, 0.0), SimpleVote(1, 0.0, 0.0), SimpleVote(1, 0.0, 0.0)])
    assert r.pred == 1 and np.all(np.isfinite(r.weights))


def test_empty_and_invalid_votes():
    with pytest.raises(NoVotesError):
        consensus([])
    with pytest.raises(ValueError):
        consensus([SimpleVote(4, 0.5, 0.5)])
    with pytest.raises(ValueError):
        consensus([SimpleVote(0, float("nan"), 0.5)])
