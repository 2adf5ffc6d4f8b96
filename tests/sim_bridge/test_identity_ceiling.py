"""The position-only bound of ``swarm eval association`` on hand-built walks."""

import numpy as np
import pytest

from sim_bridge.identity_ceiling import coin_flip_idf1, partings, position_ceiling


def _apart(frames: int, workers: int) -> np.ndarray:
    """Workers standing 5 m apart on a line for ``frames`` frames."""
    xy = np.zeros((frames, workers, 2))
    xy[:, :, 0] = 5.0 * np.arange(workers)
    return xy


def test_a_long_stay_together_parts_once_a_brief_crossing_not_at_all():
    xy = _apart(60, 2)
    xy[10:20, 1] = xy[10:20, 0] + [0.1, 0.0]  # 10 frames side by side, apart from 20 on
    xy[40:42, 1] = xy[40:42, 0]  # a two-frame crossing
    assert partings(xy, 0.3, 5) == [(20, 0, 1)]
    assert partings(xy, 0.3, 2) == [(20, 0, 1), (42, 0, 1)]


def test_workers_who_start_together_part_however_short_and_staying_till_the_end_never():
    xy = _apart(30, 3)
    xy[:2, 2] = xy[:2, 0]  # together in the first two frames only
    xy[25:, 1] = xy[25:, 0]  # together until the end
    assert partings(xy, 0.3, 5) == [(2, 0, 2)]


def test_no_parting_keeps_every_name_and_one_half_way_costs_a_quarter():
    rng = np.random.default_rng(0)
    assert coin_flip_idf1(100, 3, [], 8, rng) == 1.0
    # Two workers, one coin flip at half time: 1.0 if it keeps, 0.5 if it swaps.
    assert coin_flip_idf1(100, 2, [(50, 0, 1)], 4000, rng) == pytest.approx(0.75, abs=0.02)
    # A third worker never involved: 1.0 or (50 + 50 + 100) / 300.
    assert coin_flip_idf1(100, 3, [(50, 0, 1)], 4000, rng) == pytest.approx(
        (1.0 + 2.0 / 3.0) / 2.0, abs=0.02)


def test_a_coarser_resolution_never_allows_more_and_the_draws_are_seeded():
    xy = _apart(80, 2)
    xy[10:30, 1] = xy[10:30, 0] + [0.25, 0.0]  # 0.25 m apart: resolved at 0.2, not at 0.3
    xy[50:70, 1] = xy[50:70, 0] + [0.1, 0.0]  # 0.1 m apart: resolved at neither
    bound = position_ceiling([xy], (0.2, 0.3, 0.5), seed=3)
    assert list(bound) == ["0.2", "0.3", "0.5"]
    assert 1.0 > bound["0.2"] > bound["0.3"] >= bound["0.5"]
    assert position_ceiling([xy], (0.3,), seed=3) == {"0.3": bound["0.3"]}


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="frames, workers, 2"):
        partings(np.zeros((10, 2)), 0.3, 5)
    with pytest.raises(ValueError, match="resolution_m"):
        partings(_apart(10, 2), 0.0, 5)
    with pytest.raises(ValueError, match=">= 1"):
        coin_flip_idf1(0, 2, [], 8, np.random.default_rng(0))
