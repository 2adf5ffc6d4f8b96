"""Top-down picture of an episode: floor, stations, obstacles, robots and their camera cones,
the workers' paths coloured by the station they were heading to. Drawn from the recorded
episode itself, so the picture shows the data, not an idealised plan."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from sim_bridge.layout import Layout, load_layout
from swarm.classes import ACTIONS
from swarm.data.episode import Episode

PX_PER_M = 48
MARGIN_PX = 40
# BGR colour per station (storage, workstation, assembly, manufacturing).
STATION_BGR = ((60, 140, 230), (200, 120, 40), (60, 170, 60), (160, 60, 170))
CONE_RANGE_M = 7.0


def _to_px(xy: np.ndarray, floor_h_m: float) -> np.ndarray:
    xy = np.asarray(xy, dtype=np.float64)
    x = MARGIN_PX + xy[..., 0] * PX_PER_M
    y = MARGIN_PX + (floor_h_m - xy[..., 1]) * PX_PER_M
    return np.stack([x, y], axis=-1).round().astype(np.int32)


def draw_episode(ep: Episode, layout: Layout | None = None, max_frames: int | None = None
                 ) -> np.ndarray:
    layout = layout or load_layout(ep.meta["layout"])
    W, H = layout.floor_m
    img = np.full((int(H * PX_PER_M) + 2 * MARGIN_PX + 30, int(W * PX_PER_M) + 2 * MARGIN_PX, 3),
                  255, np.uint8)
    fh = H
    cv2.rectangle(img, tuple(_to_px(np.array([0, H]), fh)), tuple(_to_px(np.array([W, 0]), fh)),
                  (235, 235, 235), -1)
    for gx in range(int(W) + 1):
        cv2.line(img, tuple(_to_px(np.array([gx, 0]), fh)), tuple(_to_px(np.array([gx, H]), fh)),
                 (220, 220, 220), 1)
    for gy in range(int(H) + 1):
        cv2.line(img, tuple(_to_px(np.array([0, gy]), fh)), tuple(_to_px(np.array([W, gy]), fh)),
                 (220, 220, 220), 1)
    T = ep.num_frames if max_frames is None else min(max_frames, ep.num_frames)

    # Camera cones at the first frame, translucent.
    overlay = img.copy()
    for r, _name in enumerate(ep.robots):
        x, y, yaw = ep.pose[r, 0]
        fx, width = float(ep.camera[r, 0]), float(ep.camera[r, 4])
        half = np.arctan2(width / 2.0, fx)
        angles = np.linspace(yaw - half, yaw + half, 16)
        rim = [np.array([x, y]) + CONE_RANGE_M * np.array([np.cos(a), np.sin(a)])
               for a in angles]
        pts = [np.array([x, y]), *rim]
        cv2.fillPoly(overlay, [_to_px(np.array(pts), fh)], (200, 230, 250))
    img = cv2.addWeighted(overlay, 0.55, img, 0.45, 0)

    if ep.meta.get("scenario", 3) != 1:
        for ob in layout.obstacles:
            cv2.fillPoly(img, [_to_px(ob.footprint(), fh)], (90, 90, 90))
            c = _to_px(np.array(ob.xy), fh)
            cv2.putText(img, f"{ob.kind} {ob.height_m:.1f}m", (int(c[0]) - 30, int(c[1]) + 4),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.33, (255, 255, 255), 1, cv2.LINE_AA)
    for st in layout.stations:
        col = STATION_BGR[st.action]
        for o in st.objects:
            cv2.fillPoly(img, [_to_px(o.footprint(), fh)], col)
            cv2.polylines(img, [_to_px(o.footprint(), fh)], True, (40, 40, 40), 1)
        spot = _to_px(np.array(st.work_spot), fh)
        cv2.drawMarker(img, tuple(int(v) for v in spot), col, cv2.MARKER_CROSS, 14, 2)
        cx, cy = np.mean([o.xy for o in st.objects], axis=0)
        p = _to_px(np.array([cx, cy + 1.1]), fh)
        cv2.putText(img, f"{st.action} {st.name}", (int(p[0]) - 40, int(p[1])),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, col, 2, cv2.LINE_AA)

    # Robot trajectories (scenario 3) and robots at the first frame.
    for r, name in enumerate(ep.robots):
        path = _to_px(ep.pose[r, :T, :2], fh)
        if np.ptp(ep.pose[r, :T, :2], axis=0).max() > 0.05:
            cv2.polylines(img, [path], False, (120, 120, 120), 1, cv2.LINE_AA)
        x, y, yaw = ep.pose[r, 0]
        c = _to_px(np.array([x, y]), fh)
        cv2.circle(img, tuple(int(v) for v in c), 9, (30, 30, 30), -1)
        tip = _to_px(np.array([x, y]) + 0.6 * np.array([np.cos(yaw), np.sin(yaw)]), fh)
        cv2.line(img, tuple(int(v) for v in c), tuple(int(v) for v in tip), (0, 0, 255), 2)
        cv2.putText(img, name, (int(c[0]) + 10, int(c[1]) - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    (0, 0, 0), 2, cv2.LINE_AA)

    # Worker paths, each segment coloured by the label of that frame.
    for hi in range(len(ep.humans)):
        pts = _to_px(ep.truth_pos[:T, hi], fh)
        labels = ep.truth_label[:T, hi]
        for f in range(1, T):
            cv2.line(img, tuple(int(v) for v in pts[f - 1]), tuple(int(v) for v in pts[f]),
                     STATION_BGR[int(labels[f])], 2, cv2.LINE_AA)
        cv2.circle(img, tuple(int(v) for v in pts[0]), 6, (0, 0, 0), 2)
        cv2.drawMarker(img, tuple(int(v) for v in pts[T - 1]), (0, 0, 0), cv2.MARKER_SQUARE, 10, 2)

    seen = ep.human_seen()[:, :T].mean()
    title = (f"scenario {ep.meta.get('scenario')}  layout {layout.name}  {T / ep.fps:.0f} s  "
             f"robots {len(ep.robots)}  human seen {seen:.0%} of robot-frames   "
             f"path colour = label: " + ", ".join(f"{i} {a}" for i, a in enumerate(ACTIONS)))
    cv2.putText(img, title, (MARGIN_PX, img.shape[0] - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.42,
                (0, 0, 0), 1, cv2.LINE_AA)
    return img


def save_preview(ep: Episode, path: str | Path, max_frames: int | None = None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), draw_episode(ep, max_frames=max_frames)):
        raise OSError(f"could not write {path}")
    return path
