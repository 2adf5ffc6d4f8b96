"""The robot's `seen` message of one frame, built from its own observation (interim).

Until the per-robot tracker and the cross-robot association take over, a robot keys the humans
it sees by the person rows' ``tracks`` (the oracle id with ``--ids oracle``, a frame-local id
otherwise) and fills the association fields as well as one frame allows: the floor position
of the box through the robot's own (noisy) pose, no velocity, a range-dependent uncertainty
and the box's mean colour as the appearance descriptor; ``born`` is the frame at which this
robot first saw the id in the episode.
"""

from __future__ import annotations

import numpy as np

from codec import SeenMsg
from swarm.geometry import floor_from_boxes
from swarm.observation import FrameObservation

# Position std of a floor point placed from one box: a base and a share of the range (the box
# bottom's pixel error grows with distance).
STD_BASE_M = 0.1
STD_PER_M = 0.05


def seen_msg(robot: str, obs: FrameObservation, ts: float, born: dict[int, int]) -> SeenMsg:
    """The humans of ``obs`` (one row each: the most confident) and where they are.

    ``born`` (id -> first frame seen) is updated in place with the ids new in this frame.
    """
    best: dict[int, int] = {}
    for i in np.flatnonzero(obs.classes == 0):
        h = int(obs.tracks[i])
        if h >= 0 and (h not in best or obs.confs[i] > obs.confs[best[h]]):
            best[h] = int(i)
    humans = sorted(best)
    rows = np.array([best[h] for h in humans], dtype=np.int64)
    floor = floor_from_boxes(obs.boxes_px[rows], obs.classes[rows], obs.camera, obs.pose)
    for h in humans:
        born.setdefault(h, int(obs.frame))
    k = len(humans)
    return SeenMsg(robot=robot, frame=int(obs.frame), ts=ts, humans=humans, det=rows,
                   pos=floor.world_xy.reshape(k, 2), vel=np.zeros((k, 2)),
                   std=STD_BASE_M + STD_PER_M * floor.range_m,
                   app=np.clip(obs.colors[rows], 0.0, 1.0), born=[born[h] for h in humans])
