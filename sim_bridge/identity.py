"""Anonymous detections: what a camera knows of who it sees (nothing), and the truth kept aside.

A simulator knows which worker each person detection is; a real camera does not. ``anonymize``
takes an observation whose person rows carry the true worker id in ``tracks`` (and keypoints
keyed by it) and returns one in which the person rows are sorted by their box (left edge first,
then the other corners and the confidence, so that two people clipped at the image border still
get an order that comes from the image, not from who they are), ``tracks`` are frame-local ids
0..K-1 in that order, objects keep -1 and keypoints are keyed by the local ids. The true id of
every row goes back separately, for scoring only.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from codec import NO_TRACK
from swarm.classes import ObjectClass
from swarm.observation import FrameObservation


def true_ids(obs: FrameObservation) -> np.ndarray:
    """(M,) int64: the worker id of each person row of an oracle observation, -1 for objects."""
    persons = np.asarray(obs.classes) == int(ObjectClass.HUMAN)
    return np.where(persons, np.asarray(obs.tracks, dtype=np.int64), NO_TRACK).astype(np.int64)


def anonymize(obs: FrameObservation) -> tuple[FrameObservation, np.ndarray]:
    """(anonymous observation, (M,) true worker id of each of its rows, -1 for objects).

    Only the person rows move, among the rows persons occupy; objects keep their rows.
    """
    truth = true_ids(obs)
    rows = np.flatnonzero(np.asarray(obs.classes) == int(ObjectClass.HUMAN))
    box = np.asarray(obs.boxes_px, dtype=np.float64).reshape(-1, 4)[rows]
    conf = np.asarray(obs.confs, dtype=np.float64)[rows]
    # np.lexsort sorts by the last key first: x1, then y1, x2, y2, confidence.
    order = rows[np.lexsort((conf, box[:, 3], box[:, 2], box[:, 1], box[:, 0]))]
    perm = np.arange(len(obs.classes))
    perm[rows] = order
    tracks = np.full(len(perm), NO_TRACK, dtype=np.int64)
    tracks[rows] = np.arange(len(rows))
    kps = {}
    for local, src in enumerate(order):
        kp = obs.keypoints.get(int(truth[src]))
        if kp is not None:
            kps[local] = kp
    out = replace(obs, classes=np.asarray(obs.classes)[perm],
                  boxes_px=np.asarray(obs.boxes_px)[perm], confs=np.asarray(obs.confs)[perm],
                  tracks=tracks, colors=np.asarray(obs.colors)[perm], keypoints=kps)
    return out, truth[perm]
