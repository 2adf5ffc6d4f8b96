"""The paper's three scenarios as configuration of one world.

1: no obstacles, static robots, near-straight walks; 2: static obstacles, static robots;
3: obstacles and robots on patrol. The layout (with its two close stations) is the same in all.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ScenarioConfig:
    scenario: int
    obstacles: bool
    robots_move: bool
    # Standard deviation of the walker's sideways drift from the planned path: people do not
    # walk on the centre line of a corridor.
    wobble_m: float
    # Chance per walk that the worker stops on the way (a word with a colleague, a phone).
    pause_prob: float
    # Chance per walk that the worker turns to another station part-way.
    change_mind_prob: float
    # Chance per walk that the worker goes by way of somewhere else on the floor (a rack to
    # pick a part from, a colleague): the path bends where no straight extrapolation expects.
    detour_prob: float = 0.0

    def __post_init__(self) -> None:
        if self.scenario not in (1, 2, 3):
            raise ValueError(f"scenario must be 1, 2 or 3, got {self.scenario}")
        for name in ("pause_prob", "change_mind_prob", "detour_prob"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be a probability")


SCENARIOS: dict[int, ScenarioConfig] = {
    1: ScenarioConfig(1, obstacles=False, robots_move=False, wobble_m=0.08, pause_prob=0.15,
                      change_mind_prob=0.08),
    2: ScenarioConfig(2, obstacles=True, robots_move=False, wobble_m=0.15, pause_prob=0.25,
                      change_mind_prob=0.15, detour_prob=0.3),
    3: ScenarioConfig(3, obstacles=True, robots_move=True, wobble_m=0.15, pause_prob=0.25,
                      change_mind_prob=0.15, detour_prob=0.3),
}


def scenario_config(scenario: int) -> ScenarioConfig:
    try:
        return SCENARIOS[int(scenario)]
    except KeyError:
        raise ValueError(f"unknown scenario {scenario}; choose 1, 2 or 3") from None
