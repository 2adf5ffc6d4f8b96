"""The peer's side of the camera frame: codec FrameMsg -> swarm FrameObservation.

The sim bridge (sim_bridge/bridge.py) does the opposite on its side with its own small
function; the two are tested against each other (tests/peer/test_frames.py). A user's own
detector publishes FrameMsg on ``swarm/<fleet>/sim/<robot>/frame`` and this is all the peer
needs of it.
"""

from __future__ import annotations

import numpy as np

from codec import FrameMsg
from swarm.observation import CameraModel, FrameObservation


def observation_from_msg(msg: FrameMsg) -> FrameObservation:
    """A FrameObservation with the message's detections (copies; the message stays intact)."""
    return FrameObservation(
        robot=msg.robot,
        frame=int(msg.frame),
        t_s=float(msg.t),
        pose=np.asarray(msg.pose, dtype=np.float32).copy(),
        camera=CameraModel.from_array(msg.cam),
        classes=np.asarray(msg.cls, dtype=np.int64).copy(),
        boxes_px=np.asarray(msg.box, dtype=np.float32).reshape(-1, 4).copy(),
        confs=np.asarray(msg.conf, dtype=np.float32).copy(),
        tracks=np.asarray(msg.track, dtype=np.int64).copy(),
        colors=np.asarray(msg.color, dtype=np.float32).reshape(-1, 3).copy(),
        keypoints={int(h): np.asarray(kp, dtype=np.float32).copy() for h, kp in msg.kp.items()},
        visibility=float(msg.vis),
    )
