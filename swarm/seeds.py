"""The seed policy: which simulator seeds train, which evaluate, and how they are derived.

Every command turns the user's ``--seed K`` into per-episode simulator seeds here, never on
its own. Two steps:

1. ``derived_seed(K, scenario, purpose)``: a 31-bit seed hashed (``SeedSequence``) from the
   user seed, the scenario and a purpose tag (``"train"`` or ``"eval"``). The tags differ, so
   the hash inputs of a training and an evaluation request never coincide, whatever K the
   user passes to either command.
2. ``episode_seeds(seed, n)``: n independent per-episode seeds spawned from it; prefix-stable
   (the first n of a request for m >= n are the n of a request for n).

A command that holds both kinds in one process (the studies' on-demand banks, ``swarm eval
ceiling``) checks them with :func:`check_disjoint`, so an overlap there is an error, not a
silent leak. ``EPISODE_SEED_POLICY`` names each command's derivation; tests/swarm/test_seeds.py
checks, for arbitrary user seeds, that no training seed of any command is an evaluation seed
of another. Seeds that never reach an episode (torch, batch order, loss draws) are derived
where they are used, from the same user seed.

Three commands feed the user's seed to the simulator without a purpose tag (``swarm
dataset``, ``swarm eval association``, ``swarm eval detection``); they are listed in
``RAW_SEED_COMMANDS``. Giving them tags would change their published figures, so they stay as
they are; no training path of the shipped bank uses them.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence

import numpy as np

PURPOSE_TAGS: dict[str, int] = {"train": 0x7A1, "eval": 0xE7A}
# The camera-noise study's evaluation episodes: one seed per (study seed, scenario).
NOISE_TAG = 0x7015E
# ``swarm eval association``: a per-scenario offset of the user's seed.
ASSOCIATION_STRIDE = 7919

RAW_SEED_COMMANDS = ("swarm dataset", "swarm eval association", "swarm eval detection")


class SeedOverlapError(ValueError):
    """Training and evaluation episodes would share a simulator seed."""


def check_user_seed(seed: int) -> int:
    """``seed`` if it can seed a ``SeedSequence`` (a whole number >= 0), else ValueError."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"a seed is a whole number >= 0, got {seed!r}")
    return int(seed)


def derived_seed(seed: int, scenario: int, purpose: str) -> int:
    """A 31-bit seed per (user seed, scenario, purpose): training and evaluation episodes of one
    user seed never share simulator seeds."""
    try:
        tag = PURPOSE_TAGS[purpose]
    except KeyError:
        raise ValueError(f"purpose is one of {sorted(PURPOSE_TAGS)}, got {purpose!r}") from None
    ss = np.random.SeedSequence([check_user_seed(seed), scenario, tag])
    return int(ss.generate_state(1)[0] & 0x7FFFFFFF)


def episode_seeds(seed: int, episodes: int) -> list[int]:
    """Independent per-episode seeds derived from one seed (same list whatever the workers)."""
    ss = np.random.SeedSequence(check_user_seed(seed))
    return [int(s.generate_state(1)[0]) for s in ss.spawn(episodes)]


def scenario_episode_seeds(seed: int, scenario: int, purpose: str, episodes: int) -> list[int]:
    """The simulator seeds of ``episodes`` episodes of ``scenario`` for ``purpose``."""
    return episode_seeds(derived_seed(seed, scenario, purpose), episodes)


def noise_study_seed(seed: int, scenario: int) -> int:
    """The camera-noise study's one seed per (study seed, scenario), shared by every level."""
    ss = np.random.SeedSequence([check_user_seed(seed), scenario, NOISE_TAG])
    return int(ss.generate_state(1)[0] & 0x7FFFFFFF)


def association_seeds(seed: int, scenario: int, episodes: int) -> list[int]:
    """``swarm eval association``'s episode seeds of one scenario (a raw-seed command)."""
    return episode_seeds(seed + ASSOCIATION_STRIDE * scenario, episodes)


def repeat_seed(train_seed: int, size: int, feature_set: int, repeat: int) -> int:
    """The ceiling study's torch and batch-order seed of one GRU; repeat 0 keeps the
    single-run seed."""
    key = [train_seed, size, feature_set] + ([repeat] if repeat else [])
    return int(np.random.SeedSequence(key).generate_state(1)[0])


def augment_rng(seed: int, scenario: int | None = None) -> np.random.Generator:
    """The draws of the recolouring augmentation: of one scenario's training episodes (the
    studies' banks), or of all of them (``swarm train --vary-appearance``, no scenario)."""
    key = [seed, 0xC01] if scenario is None else [seed, scenario, 0xC01]
    return np.random.default_rng(np.random.SeedSequence(key))


def check_disjoint(train: Collection[int], evaluate: Collection[int], what: str = "") -> None:
    """SeedOverlapError if a training episode seed is also an evaluation one."""
    shared = set(train) & set(evaluate)
    if shared:
        raise SeedOverlapError(f"{what or 'episodes'}: training and evaluation share simulator "
                               f"seeds {sorted(shared)[:5]}")


# Each command's episode seeds as (purpose, seeds(user_seed, scenario, episodes)).
SeedRule = Callable[[int, int, int], Sequence[int]]


def _tagged(purpose: str) -> SeedRule:
    return lambda seed, scenario, n: scenario_episode_seeds(seed, scenario, purpose, n)


EPISODE_SEED_POLICY: dict[str, tuple[str, SeedRule]] = {
    "swarm train": ("train", _tagged("train")),
    "swarm eval STUDY (on-demand banks)": ("train", _tagged("train")),
    "swarm eval ceiling (training walks)": ("train", _tagged("train")),
    "swarm eval scenarios / baselines": ("eval", _tagged("eval")),
    "swarm eval STUDY": ("eval", _tagged("eval")),
    "swarm eval ceiling (test walks)": ("eval", _tagged("eval")),
    "swarm eval noise": ("eval", lambda seed, scenario, n:
                         episode_seeds(noise_study_seed(seed, scenario), n)),
}
