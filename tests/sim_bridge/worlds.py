"""Worlds for the simulator tests."""

from __future__ import annotations

from sim_bridge.world import World, WorldFrame


def stepped_world(seed: int, steps: int, robots: int = 16, humans: int = 3
                  ) -> tuple[World, WorldFrame]:
    """A scenario-3 world of ``robots`` robots and ``humans`` workers, reset with ``seed`` and
    stepped ``steps`` times (workers and robots on the move), and its last frame."""
    world = World(3, num_robots=robots, num_humans=humans)
    wf = world.reset(seed=seed)
    for _ in range(steps):
        wf = world.step()
    return world, wf
