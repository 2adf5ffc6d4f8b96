"""Who each ONNX person detection is, from the renderer's instance masks: for scoring only.

A YOLO model knows nothing of who it sees; its person rows carry frame-local ids. The simulator
scores decisions per true worker, so the world (``sim_bridge.world``) gives each person row the
id of the worker whose rendered pixels fill most of its box, as the pixel detector's rows carry
their clothing colour's worker. The observation then goes through the world's ids mode like any
other (anonymised by default): the truth is kept aside, never on a robot's path. A person box
over no worker's pixels is a false positive: it gets an id no worker has.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sim_bridge.render.renderer import RenderedView
from swarm.classes import ObjectClass
from swarm.observation import FrameObservation

# Ids of false-positive person rows start here (worker ids are 1..8).
FALSE_PERSON_ID = 1000
# A worker's pixels must fill this share of the box for the row to be that worker.
MIN_FILL = 0.05


def label_persons(obs: FrameObservation, view: RenderedView) -> FrameObservation:
    """``obs`` with each person row's track set to the true worker id it shows (keypoints
    re-keyed with it); object rows unchanged."""
    if view.instances is None or view.instance_keys is None:
        raise ValueError("label_persons needs a view rendered with labels")
    humans = {1 + i: hid for i, (kind, hid) in enumerate(view.instance_keys) if kind == "human"}
    tracks = np.asarray(obs.tracks, dtype=np.int64).copy()
    kps: dict[int, np.ndarray] = {}
    taken: set[int] = set()
    rows = np.flatnonzero(np.asarray(obs.classes) == int(ObjectClass.HUMAN))
    # Best boxes first: two boxes on one worker, the better one is that worker.
    for n, r in enumerate(rows[np.argsort(-np.asarray(obs.confs)[rows], kind="stable")]):
        x1, y1, x2, y2 = (int(v) for v in obs.boxes_px[r])
        crop = view.instances[y1:y2 + 1, x1:x2 + 1]
        best, best_px = FALSE_PERSON_ID + n, 0
        for inst, hid in humans.items():
            px = int(np.count_nonzero(crop == inst))
            if px > best_px and hid not in taken and px >= MIN_FILL * max(crop.size, 1):
                best, best_px = hid, px
        taken.add(best)
        kp = obs.keypoints.get(int(tracks[r]))
        tracks[r] = best
        if kp is not None:
            kps[best] = kp
    return replace(obs, tracks=tracks, keypoints=kps)
