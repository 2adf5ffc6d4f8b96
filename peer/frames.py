"""The peer's side of the camera frame: codec FrameMsg -> swarm FrameObservation.

The sim bridge (sim_bridge/bridge.py) does the opposite on its side with its own small
function; the two are tested against each other (tests/peer/test_frames.py). A user's own
detector publishes FrameMsg on ``swarm/<fleet>/sim/<robot>/frame`` and this is all the peer
needs of it.
"""

from __future__ import annotations

import numpy as np

from codec import PERSON_CLASS, FrameMsg
from swarm.observation import CameraModel, FrameObservation


def observation_from_msg(msg: FrameMsg) -> FrameObservation:
    """A FrameObservation with the message's detections (copies; the message stays intact).

    The wire keys keypoints by detection row; the observation keys them by track id. When the
    person rows carry distinct track ids >= 0 those are the keys; otherwise (a detector that
    sends -1, or repeats an id) the person rows get frame-local ids 0..K-1 in row order, which
    then replace their tracks too, so that every person row still has its own key.
    """
    tracks = np.asarray(msg.track, dtype=np.int64).copy()
    persons = np.flatnonzero(np.asarray(msg.cls) == PERSON_CLASS)
    own = tracks[persons]
    if not ((own >= 0).all() and len(set(own.tolist())) == len(own)):
        tracks[persons] = np.arange(len(persons))
    return FrameObservation(
        robot=msg.robot,
        frame=int(msg.frame),
        t_s=float(msg.t),
        pose=np.asarray(msg.pose, dtype=np.float32).copy(),
        camera=CameraModel.from_array(msg.cam),
        classes=np.asarray(msg.cls, dtype=np.int64).copy(),
        boxes_px=np.asarray(msg.box, dtype=np.float32).reshape(-1, 4).copy(),
        confs=np.asarray(msg.conf, dtype=np.float32).copy(),
        tracks=tracks,
        colors=np.asarray(msg.color, dtype=np.float32).reshape(-1, 3).copy(),
        keypoints={int(tracks[d]): np.asarray(kp, dtype=np.float32).copy()
                   for d, kp in msg.kp.items()},
        visibility=float(msg.vis),
    )
