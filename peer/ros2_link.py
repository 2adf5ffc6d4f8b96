"""The peer's ROS 2 side on its Zenoh session: a ROS node ``swarm_peer`` in the robot's
namespace (graph tokens as rmw_zenoh's), its input topics feeding the engine's own-frame path
and its decisions published as WorkerIntent / ModeChange (docs/ros2.md).

Zenoh's callbacks only enqueue (``put``); ``on_sample`` runs on the node's loop thread.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from codec import DecisionMsg
from peer.ros2_input import Ros2Input, Ros2InputConfig
from peer.ros2_output import Ros2Output
from ros2link.node import Ros2Node

log = logging.getLogger(__name__)

NODE_NAME = "swarm_peer"


class Ros2Link:
    def __init__(self, session: Any, engine: Any, cfg: Ros2InputConfig,
                 put: Callable[[tuple[Any, ...]], None]) -> None:
        self.engine = engine
        self.node = Ros2Node(session, cfg.domain, cfg.namespace, NODE_NAME)
        self.input = Ros2Input(cfg, engine.me, engine.guard.reject)
        self.output = Ros2Output(self.node, cfg.rate_hz)
        for relative, typename in cfg.topics().items():
            def on_sample(sample: Any, relative: str = relative) -> None:
                att = sample.attachment
                put(("ros2", relative, (str(sample.key_expr), sample.payload.to_bytes(),
                                        None if att is None else att.to_bytes())))

            self.node.subscribe_raw(relative, typename, on_sample, any_type=True)

    def on_sample(self, relative: str, item: tuple[str, bytes, bytes | None]) -> None:
        key, payload, attachment = item
        try:
            frames = self.input.on_sample(relative, key, payload, attachment)
        except Exception:  # a bug (or a detector failure) must not kill the robot
            self.engine.errors += 1
            log.exception("%s: error handling ROS 2 %s", self.engine.me, relative)
            return
        if frames:
            self.engine.on_own_frames(frames)

    def on_decision(self, msg: DecisionMsg) -> None:
        self.output.on_decision(msg)

    def stats(self) -> dict[str, Any]:
        """For the info and summary: messages taken per input topic, published per output
        (the refusals are with the guard's, ``rejected_by_reason``)."""
        return {"namespace": self.node.ident.namespace, "domain": self.node.ident.domain,
                "taken": dict(sorted(self.input.taken.items())), "sent": dict(self.output.sent)}

    def close(self) -> None:
        self.node.close()
