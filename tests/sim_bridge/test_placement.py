"""Robots beyond the layout's own: placed by the coverage search, the same every time."""

import numpy as np
import pytest

from sim_bridge.layout import load_layout
from sim_bridge.placement import MIN_SPACING_M, place_robots
from sim_bridge.planner import OccupancyGrid
from sim_bridge.robots import ROBOT_RADIUS_M
from sim_bridge.world import World


def test_added_robots_are_free_spaced_deterministic_and_patrol():
    layout = load_layout()
    big = place_robots(layout, 12)
    assert [r.id for r in big.robots] == [f"r{i + 1}" for i in range(12)]
    assert big.robots[:6] == layout.robots  # the hand-placed ones stay
    assert place_robots(layout, 12) == big  # no random draw
    assert place_robots(layout, 4) is layout
    grid = OccupancyGrid(layout.floor_m, [o.footprint() for o in layout.obstacles]
                         + [o.footprint() for o in layout.objects], ROBOT_RADIUS_M + 0.15)
    xy = np.array([r.pose[:2] for r in big.robots])
    for i, r in enumerate(big.robots[6:], start=6):
        assert grid.is_free(r.pose[:2])
        assert np.min(np.linalg.norm(xy[:i] - xy[i], axis=1)) >= MIN_SPACING_M - 1e-9
        assert len(r.patrol) == 2 and grid.is_free(r.patrol[1])
    with pytest.raises(ValueError, match=r"1\.\.32"):
        place_robots(layout, 33)


def test_a_sixteen_robot_world_runs_every_camera():
    w = World(3, 16, 3)
    w.reset(seed=0)
    frame = w.step()
    assert [o.robot for o in frame.observations] == [f"r{i + 1}" for i in range(16)]
    poses = np.array([r.pose[:2] for r in w.robots])
    assert len({tuple(np.round(p, 1)) for p in poses}) == 16  # nobody parked on another
