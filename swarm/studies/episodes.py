"""Episode helpers: the first k robots of a recorded episode."""

from __future__ import annotations

from dataclasses import replace

from swarm.data.episode import Episode


def first_robots(ep: Episode, k: int) -> Episode:
    """``ep`` as seen by its first ``k`` robots only (the others' detections removed).

    The workers walk exactly as they did, so counts 1..R compare on the same trajectories.
    """
    R = len(ep.robots)
    if not 1 <= k <= R:
        raise ValueError(f"keep 1..{R} robots, asked for {k}")
    keep = ep.det_rf[:, 0] < k
    return replace(
        ep, meta={**ep.meta, "robots": ep.robots[:k]}, pose=ep.pose[:k], camera=ep.camera[:k],
        visibility=ep.visibility[:k], det_rf=ep.det_rf[keep], det_cls=ep.det_cls[keep],
        det_box=ep.det_box[keep], det_conf=ep.det_conf[keep], det_track=ep.det_track[keep],
        det_color=ep.det_color[keep], kp=ep.kp[:k], kp_seen=ep.kp_seen[:k])
