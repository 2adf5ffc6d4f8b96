"""Detection under camera damage: the sensor-noise study's detection half (issue 6).

For each damage level a world with the pixel detector runs a seeded episode; on the very same
frames the geometric detector is asked too (``World.geometric_observations``), so the pixel
detector's recall is measured against what a YOLO-class model would have reported. The
prediction half of the paper's table (GNN, ego, consensus accuracy) is ``swarm eval noise``.

Definitions (per robot-frame, one worker):

* ``human_detection_rate``: share of robot-frames in which the worker is reported;
* ``failed_detections``: 1 - human_detection_rate (the paper's 28% at clean equals 100 minus
  its 72% human detection rate);
* ``recall_vs_geometric``: of the robot-frames in which the geometric detector reports the
  worker, the share in which the pixel detector does too;
* ``detection_conf``: mean confidence of all reported detections;
* ``mean_nodes``: mean graph size (the worker plus every object) over robot-frames that
  report the worker;
* ``objects_per_frame``: mean number of objects reported per robot-frame.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

import numpy as np

from sim_bridge.degrade import DegradeConfig
from sim_bridge.world import EXACT_WORLD, World
from swarm.studies.noise import NOISE_LEVELS, NoiseLevel

log = logging.getLogger(__name__)


def level_damage(level: NoiseLevel) -> DegradeConfig:
    """The camera damage of one noise level, as the world applies it."""
    return DegradeConfig(blur_kernel_px=level.blur_kernel_px,
                         noise_std_8bit=level.noise_std_8bit)


def measure_detection(level: NoiseLevel, scenario: int = 2, robots: int = 3, seed: int = 0,
                      seconds: float = 30.0, human: int = 1) -> dict[str, Any]:
    """Detection figures of the pixel detector at one damage level (see module doc)."""
    w = World(scenario, robots, detector="pixels", degrade=level_damage(level), **EXACT_WORLD)
    w.reset(seed=seed)
    pix, geo, confs, nodes, objects = [], [], [], [], []
    for _ in range(round(seconds * 10)):
        wf = w.step()
        for o, g in zip(wf.observations, w.geometric_observations(), strict=True):
            seen = human in o.keypoints
            pix.append(seen)
            geo.append(human in g.keypoints)
            confs.extend(float(c) for c in o.confs)
            n_obj = int((o.classes > 0).sum())
            objects.append(n_obj)
            if seen:
                nodes.append(1 + n_obj)
    p, g = np.array(pix), np.array(geo)
    hdr = float(p.mean())
    row = {**asdict(level), "blur": level.blur_kernel_px, "noise": level.noise_std_8bit,
           "robot_frames": len(p), "human_detection_rate": hdr, "failed_detections": 1.0 - hdr,
           "recall_vs_geometric": float((p & g).sum() / max(1, g.sum())),
           "geometric_human_detection_rate": float(g.mean()),
           "detection_conf": float(np.mean(confs)) if confs else 0.0,
           "mean_nodes": float(np.mean(nodes)) if nodes else 0.0,
           "objects_per_frame": float(np.mean(objects))}
    log.info("%s: human detection rate %.3f, recall vs geometric %.3f", level.name, hdr,
             row["recall_vs_geometric"])
    return row


def detection_study(levels: tuple[NoiseLevel, ...] = NOISE_LEVELS, **kwargs: Any
                    ) -> list[dict[str, Any]]:
    """``measure_detection`` at every level (same seed, same worker paths)."""
    return [measure_detection(lv, **kwargs) for lv in levels]


def pooled_detection_study(seeds: Sequence[int], levels: tuple[NoiseLevel, ...] = NOISE_LEVELS,
                           **kwargs: Any) -> list[dict[str, Any]]:
    """Per level, the detection figures pooled over one episode per seed (robot-frame
    weighted): failed detections, human detection rate, the geometric detector's rate and
    the pixel detector's recall against it."""
    rows = []
    for lv in levels:
        per = [measure_detection(lv, seed=s, **kwargs) for s in seeds]
        n = sum(r["robot_frames"] for r in per)
        geo = sum(r["geometric_human_detection_rate"] * r["robot_frames"] for r in per)
        pix = sum(r["human_detection_rate"] * r["robot_frames"] for r in per)
        both = sum(r["recall_vs_geometric"] * r["geometric_human_detection_rate"]
                   * r["robot_frames"] for r in per)
        rows.append({"blur": lv.blur_kernel_px, "noise": lv.noise_std_8bit, "robot_frames": n,
                     "human_detection_rate": round(pix / n, 4),
                     "failed_detections": round(1 - pix / n, 4),
                     "geometric_human_detection_rate": round(geo / n, 4),
                     "recall_vs_geometric": round(both / geo, 4) if geo else None})
    return rows
