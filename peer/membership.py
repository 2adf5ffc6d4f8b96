"""Who is alive: the fleet's liveliness tokens as seen by one robot.

Zenoh delivers a PUT sample when a robot's token ``swarm/<fleet>/alive/<robot>`` appears
(also, with ``history=True``, for the tokens already there when we subscribe) and a DELETE when
it goes: undeclared on a clean exit, or dropped by Zenoh when the robot's session lease
expires or its link closes. This class only keeps the book; the node feeds it samples from its
own loop, never from a Zenoh callback.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class Change:
    robot: str
    alive: bool
    t: float


@dataclass
class Membership:
    me: str
    clock: Callable[[], float] = time.monotonic
    _alive: dict[str, float] = field(default_factory=dict)  # robot -> since (clock)
    version: int = 0
    joins: int = 0
    leaves: int = 0
    history: list[Change] = field(default_factory=list)
    max_history: int = 200

    def put(self, robot: str) -> bool:
        """A token appeared; True when that changed the set."""
        if robot == self.me or robot in self._alive:
            return False
        self._alive[robot] = self.clock()
        self._changed(robot, True)
        self.joins += 1
        return True

    def delete(self, robot: str) -> bool:
        """A token vanished; True when that changed the set."""
        if robot == self.me or robot not in self._alive:
            return False
        del self._alive[robot]
        self._changed(robot, False)
        self.leaves += 1
        return True

    def _changed(self, robot: str, alive: bool) -> None:
        self.version += 1
        self.history.append(Change(robot, alive, self.clock()))
        if len(self.history) > self.max_history:
            del self.history[: len(self.history) - self.max_history]

    def is_alive(self, robot: str) -> bool:
        return robot == self.me or robot in self._alive

    def peers(self) -> list[str]:
        """The other live robots, sorted."""
        return sorted(self._alive)

    def everyone(self) -> list[str]:
        """This robot and the other live ones, sorted."""
        return sorted([*self._alive, self.me])

    def __len__(self) -> int:
        return len(self._alive)
