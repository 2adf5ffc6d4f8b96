"""The seed policy: no training episode of any command is an evaluation episode of another."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm import seeds
from swarm.seeds import (
    EPISODE_SEED_POLICY,
    SeedOverlapError,
    check_disjoint,
    derived_seed,
    episode_seeds,
)

TRAIN = [rule for purpose, rule in EPISODE_SEED_POLICY.values() if purpose == "train"]
EVAL = [rule for purpose, rule in EPISODE_SEED_POLICY.values() if purpose == "eval"]
user_seed = st.integers(min_value=0, max_value=2**63)
scenario = st.sampled_from([1, 2, 3])


def test_every_command_has_a_purpose_and_both_kinds_exist():
    assert {p for p, _ in EPISODE_SEED_POLICY.values()} == {"train", "eval"}
    assert TRAIN and EVAL


@settings(max_examples=300, deadline=None)
@given(train_seed=user_seed, eval_seed=user_seed, train_scenario=scenario,
       eval_scenario=scenario)
def test_training_and_evaluation_episode_seeds_never_overlap(train_seed, eval_seed,
                                                             train_scenario, eval_scenario):
    # Equal user seeds are the likeliest mistake; hypothesis tries them as well.
    for tr in TRAIN:
        for ev in EVAL:
            for a, b in ((train_seed, eval_seed), (train_seed, train_seed)):
                check_disjoint(tr(a, train_scenario, 40), ev(b, eval_scenario, 30))


@settings(max_examples=100, deadline=None)
@given(seed=user_seed, s=scenario, n=st.integers(1, 40), m=st.integers(0, 40))
def test_episode_seeds_are_prefix_stable(seed, s, n, m):
    got = seeds.scenario_episode_seeds(seed, s, "eval", n + m)
    assert got[:n] == seeds.scenario_episode_seeds(seed, s, "eval", n)
    assert len(set(got)) == len(got)


def test_the_policy_keeps_the_seeds_the_figures_were_made_with():
    # The derivation behind the shipped bank and every published figure: changing it changes
    # them all, so it is pinned (SeedSequence of [seed, scenario, tag], 31 bits).
    for purpose, tag in (("train", 0x7A1), ("eval", 0xE7A)):
        want = int(np.random.SeedSequence([1000, 3, tag]).generate_state(1)[0] & 0x7FFFFFFF)
        assert derived_seed(1000, 3, purpose) == want
    want = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(7).spawn(3)]
    assert episode_seeds(7, 3) == want


@pytest.mark.parametrize("bad", [-1, 1.5, "3", True])
def test_a_seed_that_cannot_seed_is_a_clear_error(bad):
    with pytest.raises(ValueError, match="seed"):
        derived_seed(bad, 3, "train")
    with pytest.raises(ValueError, match="purpose"):
        derived_seed(0, 3, "test")


def test_an_overlap_is_an_error():
    with pytest.raises(SeedOverlapError, match="share"):
        check_disjoint([1, 2, 3], [3, 4])
