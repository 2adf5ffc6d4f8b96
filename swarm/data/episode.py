"""The on-disk episode format: one compressed ``.npz`` per episode, struct-of-arrays.

An episode is T frames at ``fps`` seen by R robots with H humans. Detections of all robots and
frames are stored flat with their (robot, frame) index, so one episode loads with a single
``np.load`` and no Python objects are unpickled (``allow_pickle=False``). Layout (docs/dataset.md):

  meta            0-d unicode array: JSON (scenario, layout, seed, fps, robot ids, human ids)
  pose            (R, T, 3) float32   robot pose x_m, y_m, yaw_rad
  camera          (R, 8) float32      CameraModel.as_array() per robot
  visibility      (R, T) float32      visibility ratio
  det_rf          (D, 2) int32        robot index, frame index of each detection
  det_cls         (D,) int16          class id
  det_box         (D, 4) float32      x1, y1, x2, y2 in pixels
  det_conf        (D,) float32
  det_track       (D,) int16          human id for persons, -1 for objects
  det_color       (D, 3) float32      mean RGB in [0, 1]
  kp              (R, T, H, 17, 3) float32  keypoints x_px, y_px, conf (0 where not detected)
  kp_seen         (R, T, H) bool      keypoints reported for that human
  truth_pos       (T, H, 2) float32   human position in the world, metres
  truth_label     (T, H) int8         station the human is heading to or working at (0..3)
  truth_walking   (T, H) bool         human is on the way (not dwelling at a station)
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from swarm.observation import CameraModel, FrameObservation

FORMAT_VERSION = 1


@dataclass
class Episode:
    meta: dict[str, Any]
    pose: np.ndarray
    camera: np.ndarray
    visibility: np.ndarray
    det_rf: np.ndarray
    det_cls: np.ndarray
    det_box: np.ndarray
    det_conf: np.ndarray
    det_track: np.ndarray
    det_color: np.ndarray
    kp: np.ndarray
    kp_seen: np.ndarray
    truth_pos: np.ndarray
    truth_label: np.ndarray
    truth_walking: np.ndarray

    @property
    def robots(self) -> list[str]:
        return list(self.meta["robots"])

    @property
    def humans(self) -> list[int]:
        return [int(h) for h in self.meta["humans"]]

    @property
    def num_frames(self) -> int:
        return int(self.truth_label.shape[0])

    @property
    def fps(self) -> float:
        return float(self.meta["fps"])

    def human_seen(self) -> np.ndarray:
        """(R, T, H) bool: the detector reported a box for that human."""
        seen = np.zeros(self.kp_seen.shape, dtype=bool)
        persons = self.det_cls == 0
        hidx = {h: i for i, h in enumerate(self.humans)}
        for (r, f), tr in zip(self.det_rf[persons], self.det_track[persons], strict=True):
            if int(tr) in hidx:
                seen[r, f, hidx[int(tr)]] = True
        return seen

    def _frame_slices(self) -> np.ndarray:
        """(R, T, 2) start/stop of each (robot, frame) block in the flat detection arrays."""
        R, T = self.visibility.shape
        flat = self.det_rf[:, 0].astype(np.int64) * T + self.det_rf[:, 1]
        if len(flat) and np.any(np.diff(flat) < 0):
            raise ValueError("detections are not sorted by (robot, frame)")
        keys = np.arange(R * T)
        starts = np.searchsorted(flat, keys, side="left")
        stops = np.searchsorted(flat, keys, side="right")
        return np.stack([starts, stops], axis=-1).reshape(R, T, 2)

    def observations(self) -> Iterator[list[FrameObservation]]:
        """Yield, frame by frame, the list of every robot's FrameObservation."""
        slices = self._frame_slices()
        cams = [CameraModel.from_array(c) for c in self.camera]
        R, T = self.visibility.shape
        for f in range(T):
            yield [self.observation(r, f, slices, cams) for r in range(R)]

    def observation(
        self, r: int, f: int, slices: np.ndarray | None = None,
        cams: list[CameraModel] | None = None,
    ) -> FrameObservation:
        if slices is None:
            slices = self._frame_slices()
        a, b = slices[r, f]
        cam = cams[r] if cams is not None else CameraModel.from_array(self.camera[r])
        kps = {
            h: self.kp[r, f, i].copy()
            for i, h in enumerate(self.humans) if self.kp_seen[r, f, i]
        }
        return FrameObservation(
            robot=self.robots[r], frame=f, t_s=f / self.fps, pose=self.pose[r, f].copy(),
            camera=cam, classes=self.det_cls[a:b].astype(np.int64),
            boxes_px=self.det_box[a:b].copy(), confs=self.det_conf[a:b].copy(),
            tracks=self.det_track[a:b].astype(np.int64), colors=self.det_color[a:b].copy(),
            keypoints=kps, visibility=float(self.visibility[r, f]),
        )

    def save(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = dict(self.meta, format=FORMAT_VERSION)
        arrays = {k: getattr(self, k) for k in _ARRAY_FIELDS}
        np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Episode:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != FORMAT_VERSION:
                raise ValueError(f"{path}: episode format {meta.get('format')}, "
                                 f"expected {FORMAT_VERSION}")
            return cls(meta=meta, **{k: z[k] for k in _ARRAY_FIELDS})


_ARRAY_FIELDS = (
    "pose", "camera", "visibility", "det_rf", "det_cls", "det_box", "det_conf", "det_track",
    "det_color", "kp", "kp_seen", "truth_pos", "truth_label", "truth_walking",
)

SPLITS = ("train", "val", "test")


def episode_paths(root: str | Path, split: str) -> list[Path]:
    return sorted((Path(root) / split).glob("ep_*.npz"))


def load_split(root: str | Path, split: str) -> list[Episode]:
    return [Episode.load(p) for p in episode_paths(root, split)]
