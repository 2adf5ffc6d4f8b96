"""The peer's side of worker identity: its own frames through the tracker and fleet ids, and
the ``seen`` message as the carrier of every robot's track reports (docs/association.md).

Two modes (``PeerConfig.identity``):

- ``"track"`` (default): the frame's person detections carry only the camera's own ids; the
  robot tracks them and names them fleet-wide (:class:`swarm.tracking.RobotIdentity`).
- ``"frame"``: the frame's ``track`` ids already are fleet-wide worker ids (the simulator's
  ``--ids oracle``, or a detector node that does its own re-identification); the robot keys
  by them and still shares where it sees each worker.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codec import SeenMsg
from peer.config import IDENTITY_MODES
from swarm.observation import FrameObservation
from swarm.tracking import RobotIdentity, TrackReport, measure_persons
from swarm.tracking.measure import PLACEMENTS, ray_covariance


@dataclass
class OwnFrame:
    """obs keyed by fleet ids; seen: the message announcing it; renames {old: new} merged
    this frame; rows: fleet id -> detection row."""

    obs: FrameObservation
    seen: SeenMsg
    renames: dict[int, int]
    rows: dict[int, int]


def seen_message(robot: str, frame: int, ts: float, reports: list[TrackReport],
                 rows: dict[int, int]) -> SeenMsg:
    """The ``seen`` of one frame from this robot's reports (sorted by fleet id)."""
    reports = sorted(reports, key=lambda r: r.human)
    k = len(reports)
    return SeenMsg(
        robot=robot, frame=frame, ts=ts,
        humans=np.array([r.human for r in reports], np.int64),
        det=np.array([rows[r.human] for r in reports], np.int64),
        pos=np.array([r.xy for r in reports], np.float32).reshape(k, 2),
        vel=np.array([r.vel for r in reports], np.float32).reshape(k, 2),
        std=np.array([max(r.std_m, 1e-3) for r in reports], np.float32).reshape(k),
        app=np.clip(np.array([r.app for r in reports], np.float32).reshape(k, 3), 0.0, 1.0),
        born=np.array([r.born for r in reports], np.int64),
        since=np.array([r.since for r in reports], np.int64),
    )


def reports_of(msg: SeenMsg) -> list[TrackReport]:
    """The track reports a ``seen`` message carries."""
    pos = np.asarray(msg.pos, np.float64).reshape(-1, 2)
    vel = np.asarray(msg.vel, np.float64).reshape(-1, 2)
    app = np.asarray(msg.app, np.float64).reshape(-1, 3)
    return [TrackReport(msg.robot, int(msg.frame), int(h), int(b), pos[i], vel[i],
                        float(msg.std[i]), app[i], int(s))
            for i, (h, b, s) in enumerate(zip(msg.humans.tolist(), msg.born.tolist(),
                                              msg.since.tolist(), strict=True))]


class WorkerIds:
    """One robot's identity step (see the module docstring)."""

    def __init__(self, robot: str, mode: str = "track", naming: str = "replica",
                 detector: str = "geometric") -> None:
        if mode not in IDENTITY_MODES:
            raise ValueError(f"identity must be one of {IDENTITY_MODES}, got {mode!r}")
        if detector not in PLACEMENTS:
            raise ValueError(f"detector kind must be one of {tuple(PLACEMENTS)}, got "
                             f"{detector!r}")
        self.robot = robot
        self.mode = mode
        # How this robot's detector kind places persons on the floor (its ankles or not).
        self.placement = PLACEMENTS[detector]
        self.ident = RobotIdentity(robot, naming=naming, placement=self.placement) \
            if mode == "track" else None

    def reset(self) -> None:
        if self.ident is not None:
            self.ident.reset()

    def stats(self) -> dict[str, object]:
        """For ``info``: the mode, live tracks and what the fleet-id rules have done so far."""
        if self.ident is None:
            return {"identity": self.mode}
        return {"identity": self.mode, "tracks": len(self.ident.tracker.tracks),
                **self.ident.fleet.stats()}

    def receive(self, msg: SeenMsg) -> None:
        if self.ident is not None:
            self.ident.receive(reports_of(msg), {msg.robot: int(msg.frame)})

    def own_frame(self, obs: FrameObservation, ts: float) -> OwnFrame:
        if self.ident is not None:
            idf = self.ident.process(obs)
            return OwnFrame(idf.obs, seen_message(self.robot, obs.frame, ts, idf.reports,
                                                  idf.rows), idf.renames, idf.rows)
        # The frame's own ids: one report per distinct id, the more confident box of a pair.
        best: dict[int, int] = {}
        meas = measure_persons(obs, self.placement)
        for m in meas:
            h = m.local
            if h >= 0 and (h not in best or obs.confs[m.row] > obs.confs[best[h]]):
                best[h] = m.row
        reports = []
        for m in meas:
            if best.get(m.local) != m.row:
                continue
            std = float(np.sqrt(np.linalg.eigvalsh(ray_covariance(m.range_m, 0.0))[-1]))
            reports.append(TrackReport(self.robot, obs.frame, m.local, 0, m.xy, np.zeros(2),
                                       std, m.app, 0))
        return OwnFrame(obs, seen_message(self.robot, obs.frame, ts, reports, best), {}, best)
