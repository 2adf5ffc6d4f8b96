"""The peer's ROS 2 side on its Zenoh session: a ROS node ``swarm_peer`` in the robot's
namespace (graph tokens as rmw_zenoh's), its input topics feeding the engine's own-frame path
and its decisions published as WorkerIntent / ModeChange (docs/ros2.md).

Zenoh's callbacks only enqueue (``put``); ``on_sample`` runs on the node's loop thread.
Frames (images, detections) wait in a queue of their own bounded to ``late_frames + 1``: when
detection falls behind, the oldest are shed (``ros2_backlog``) before any detector time is
spent on them, as the native path drops frames more than ``late_frames`` behind the newest.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable
from typing import Any

from codec import DecisionMsg
from peer.ros2_input import FRAME_TOPICS, R_BACKLOG, Ros2Input, Ros2InputConfig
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
        self._frames: deque[tuple[str, tuple[str, bytes, bytes | None]]] = deque()
        self._max_frames = engine.cfg.late_frames + 1
        self._lock = threading.Lock()
        self.backlog = 0  # frames shed (written under the lock by Zenoh's threads)
        for relative, typename in cfg.topics().items():
            def on_sample(sample: Any, relative: str = relative) -> None:
                att = sample.attachment
                item = (str(sample.key_expr), sample.payload.to_bytes(),
                        None if att is None else att.to_bytes())
                if relative in FRAME_TOPICS:
                    with self._lock:
                        if len(self._frames) >= self._max_frames:
                            self._frames.popleft()
                            self.backlog += 1
                        self._frames.append((relative, item))
                    put(("ros2", None, None))  # a frame is waiting
                else:
                    put(("ros2", relative, item))

            self.node.subscribe_raw(relative, typename, on_sample, any_type=True)

    def on_sample(self, relative: str | None,
                  item: tuple[str, bytes, bytes | None] | None) -> None:
        if relative is None:  # the oldest frame waiting, if the backlog left one
            with self._lock:
                if not self._frames:
                    return
                relative, item = self._frames.popleft()
                if self.backlog:
                    self.engine.guard.by_reason[R_BACKLOG] = self.backlog
        assert item is not None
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
                "taken": dict(sorted(self.input.taken.items())), "sent": dict(self.output.sent),
                "same_slot": self.input.same_slot, "backlog": self.backlog,
                "lost": self.input.lost}

    def close(self) -> None:
        self.node.close()
