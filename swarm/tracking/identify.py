"""One robot's identity pipeline: an anonymous frame in, the frame keyed by fleet ids out.

The frame's person detections carry only the camera's own short-lived ids (``tracks``; the
keypoints are keyed by them). :class:`RobotIdentity` places them on the floor, tracks them
(:class:`~swarm.tracking.tracker.PersonTracker`), names the tracks fleet-wide
(:class:`~swarm.tracking.fleet.FleetIds`) and returns a copy of the frame whose person
``tracks`` and keypoint keys are those fleet ids, which is what the graph builder, the models
and the peers' messages are keyed by.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from swarm.observation import FrameObservation
from swarm.tracking.fleet import FleetConfig, FleetIds, TrackReport
from swarm.tracking.measure import PLACEMENTS, Placement, measure_persons
from swarm.tracking.naming import NAMINGS
from swarm.tracking.replica import FleetReplica, ReplicaConfig
from swarm.tracking.tracker import PersonTracker, TrackerConfig


@dataclass
class IdentifiedFrame:
    """obs: the frame keyed by fleet ids; reports: this robot's track reports of the frame,
    sorted by fleet id; renames: {old fleet id: new} this frame (merges and exchanges:
    apply them at once); rows: fleet id -> detection row."""

    obs: FrameObservation
    reports: list[TrackReport]
    renames: dict[int, int]
    rows: dict[int, int]


class RobotIdentity:
    """Tracker and fleet ids of one robot (see the module docstring)."""

    def __init__(self, robot: str, tracker: TrackerConfig | None = None,
                 fleet: FleetConfig | ReplicaConfig | None = None,
                 naming: str = "replica", placement: Placement | None = None) -> None:
        if naming not in NAMINGS:
            raise ValueError(f"naming must be one of {NAMINGS}, got {naming!r}")
        self.robot = robot
        self.naming = naming
        # How this robot's detector places persons on the floor (its kind's, PLACEMENTS).
        self.placement = placement or PLACEMENTS["geometric"]
        self.tracker = PersonTracker(tracker)
        want = ReplicaConfig if naming == "replica" else FleetConfig
        if fleet is not None and not isinstance(fleet, want):
            raise TypeError(f"naming {naming!r} takes a {want.__name__}, got "
                            f"{type(fleet).__name__}")
        self.fleet: FleetIds | FleetReplica = (
            FleetReplica(robot, fleet) if naming == "replica" else FleetIds(robot, fleet))

    def reset(self) -> None:
        self.tracker.reset()
        self.fleet.reset()

    def receive(self, reports: Iterable[TrackReport],
                frames: Mapping[str, int] | None = None) -> None:
        """Other robots' track reports (any frame; each is used from the next own frame) and
        the frame of each robot's message they came in (:meth:`FleetIds.receive`)."""
        self.fleet.receive(reports, frames)

    def process(self, obs: FrameObservation) -> IdentifiedFrame:
        if obs.robot != self.robot:
            raise ValueError(f"frame of {obs.robot!r} given to {self.robot!r}")
        meas = measure_persons(obs, self.placement)
        matched = self.tracker.update(obs.frame, meas)
        ids, renames, reports = self.fleet.assign(obs.frame, matched, self.tracker.tracks)
        tracks = obs.tracks.copy()
        keypoints: dict[int, np.ndarray] = {}
        rows: dict[int, int] = {}
        for m, h in zip(meas, ids, strict=True):
            tracks[m.row] = h
            rows[h] = m.row
            kp = obs.keypoints.get(m.local)
            if kp is not None:
                keypoints[h] = kp
        # A shallow copy with the two fields swapped: the arrays were validated on the way in.
        named = copy.copy(obs)
        named.tracks, named.keypoints = tracks, keypoints
        return IdentifiedFrame(named, sorted(reports, key=lambda r: r.human), renames, rows)
