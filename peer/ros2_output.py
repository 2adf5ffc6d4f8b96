"""The robot's decisions as ROS 2 messages: every DecisionMsg also as a
swarm_msgs/WorkerIntent on ``<ns>/swarm/intent``, and each change of the mode a worker is
decided with as a swarm_msgs/ModeChange on ``<ns>/swarm/mode`` (docs/ros2.md)."""

from __future__ import annotations

import logging
from typing import Any

from codec import DecisionMsg
from ros2link.messages import mode_change_msg, worker_intent_msg
from ros2link.types import MODE_CHANGE, WORKER_INTENT

log = logging.getLogger(__name__)

INTENT_TOPIC = "swarm/intent"
MODE_TOPIC = "swarm/mode"


class Ros2Output:
    def __init__(self, node: Any, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self.intent = node.publisher(INTENT_TOPIC, WORKER_INTENT)
        self.mode = node.publisher(MODE_TOPIC, MODE_CHANGE)
        self.modes: dict[int, str] = {}
        self.sent = {"intent": 0, "mode": 0}

    def on_decision(self, d: DecisionMsg) -> None:
        # The stamp of the decided frame: its slot (the input numbers frames by stamp slot).
        t = d.frame / self.rate_hz
        try:
            self.intent.put(worker_intent_msg(t, d.robot, d.human, d.frame, d.pred, d.mode,
                                              list(d.voters), d.weights))
            self.sent["intent"] += 1
            old = self.modes.get(d.human, "")
            if old != d.mode:
                self.modes[d.human] = d.mode
                self.mode.put(mode_change_msg(t, d.robot, d.human, d.frame, old, d.mode,
                                              list(d.voters)))
                self.sent["mode"] += 1
        except Exception:
            log.exception("%s: publishing the ROS 2 decision of worker %d failed", d.robot,
                          d.human)
