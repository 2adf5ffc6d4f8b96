"""Settings of one robot peer, validated once at start-up."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from codec import ID_PATTERN
from peer.delay_line import check_delay_ms
from swarm.detector_spec import parse_detector
from swarm.tracking.naming import NAMINGS

# Robot and fleet ids become single key-expression chunks (the codec's ID_PATTERN).
_ID = re.compile(ID_PATTERN)
IDENTITY_MODES = ("track", "frame")


def valid_id(text: str) -> bool:
    return isinstance(text, str) and _ID.fullmatch(text) is not None


@dataclass
class PeerConfig:
    robot: str
    fleet: str = "default"
    # Bernoulli probability of dropping each incoming message from another robot.
    drop: float = 0.0
    # Hold each incoming message from another robot this long before handling it: an
    # emulated slow link (peer/delay_line.py); 0: none.
    delay_ms: float = 0.0
    seed: int = 0
    # Path of a model bundle; None: the default bundle shipped in swarm/weights/.
    weights: str | None = None
    log_json: bool = False
    # How long a robot waits for the other live robots' embeddings of a frame, from the moment
    # its own frame arrived; then again for their votes, from the moment it voted.
    deadline_ms: float = 40.0
    vote_deadline_ms: float = 40.0
    # Peers that did not deliver a human in the previous frame (most likely they do not see
    # it) are waited for this long only; = deadline_ms waits for every live peer; None adapts
    # it to the observed delivery times (peer/gather.py).
    grace_ms: float | None = None
    # Messages more than this many frames behind the newest own frame are rejected as stale.
    stale_frames: int = 20
    # ... and this many ahead of it as implausible (bounds the buffer a liar could fill).
    future_frames: int = 50
    # Own frames (and their rounds) more than this many frames behind the newest one received
    # are dropped undecided, counted `late` (peer/freshness.py).
    late_frames: int = 2
    # A summary event every this many seconds (0: only at exit).
    summary_every_s: float = 10.0
    # At most this many rejection log lines per reason per second window.
    log_rate_per_s: float = 1.0
    # Torch threads for inference: several peers share a small machine.
    torch_threads: int = 1
    # The detector that produces this robot's frames ("geometric" | "pixels" |
    # "onnx:MODEL.onnx[,CLASSES.json]", swarm/detector_spec.py): the peer picks the bank
    # trained for its kind of detections (docs/camera.md, docs/detectors.md).
    detector: str = "geometric"
    # Who is who (peer/worker_ids.py): "track" names the frame's persons with the robot's own
    # tracker and the fleet ids the robots agree on; "frame" trusts the frame's `track` ids
    # (the simulator's --ids oracle, or a detector node that already re-identifies).
    identity: str = "track"
    # With identity "track": "replica" names by the fleet tracker every robot replicates,
    # "rules" by the naming rules over the robot's own tracks (ablation). One fleet, one
    # naming: the two read each other's reports differently.
    naming: str = "replica"
    # Own frames from ROS 2 topics instead of the sim's FrameMsg, and the decisions also as
    # ROS 2 messages (peer/ros2_input.py Ros2InputConfig; None: the native frame path).
    ros2: Any = None

    def __post_init__(self) -> None:
        if not valid_id(self.robot):
            raise ValueError(f"--robot {self.robot!r}: expected {ID_PATTERN}")
        if not valid_id(self.fleet):
            raise ValueError(f"--fleet {self.fleet!r}: expected {ID_PATTERN}")
        if not (0.0 <= float(self.drop) <= 1.0):
            raise ValueError(f"--drop must be within [0, 1], got {self.drop}")
        self.drop = float(self.drop)
        self.delay_ms = check_delay_ms(self.delay_ms)
        if int(self.seed) < 0:
            raise ValueError(f"--seed must be >= 0, got {self.seed}")
        self.seed = int(self.seed)
        for name in ("deadline_ms", "vote_deadline_ms", "grace_ms"):
            if getattr(self, name) is None and name == "grace_ms":
                continue
            v = float(getattr(self, name))
            if not (0.0 < v <= 1000.0):
                flag = "--" + name.replace("_", "-")
                raise ValueError(f"{flag} must be within (0, 1000] ms, got {v}")
            setattr(self, name, v)
        if int(self.stale_frames) < 1 or int(self.future_frames) < 1:
            raise ValueError("stale_frames and future_frames must be >= 1")
        if not 1 <= int(self.late_frames) < int(self.stale_frames):
            raise ValueError(f"--late-frames must be within 1..{int(self.stale_frames) - 1}, "
                             f"got {self.late_frames}")
        self.late_frames = int(self.late_frames)
        if float(self.summary_every_s) < 0:
            raise ValueError(f"--summary-every must be >= 0 s, got {self.summary_every_s}")
        if float(self.log_rate_per_s) <= 0:
            raise ValueError("log_rate_per_s must be > 0")
        if int(self.torch_threads) < 1:
            raise ValueError("torch_threads must be >= 1")
        if self.identity not in IDENTITY_MODES:
            raise ValueError(f"identity must be one of {IDENTITY_MODES}, got {self.identity!r}")
        if self.naming not in NAMINGS:
            raise ValueError(f"--naming must be one of {NAMINGS}, got {self.naming!r}")
        parse_detector(self.detector)  # InputError naming the flag

    @property
    def deadline_s(self) -> float:
        return self.deadline_ms / 1000.0

    @property
    def grace_s(self) -> float | None:
        return None if self.grace_ms is None else min(self.grace_ms, self.deadline_ms) / 1000.0

    @property
    def vote_deadline_s(self) -> float:
        return self.vote_deadline_ms / 1000.0
