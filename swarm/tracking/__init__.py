"""Who is who without the simulator's help: per-robot tracking and fleet-wide worker ids.

- :mod:`swarm.tracking.measure`: a frame's person detections as world-frame floor points with
  an uncertainty and an appearance descriptor, through the robot's own (noisy) pose.
- :mod:`swarm.tracking.tracker`: a constant-velocity multi-person tracker over one robot's
  detections (Kalman filter per track, Hungarian assignment, births, deaths, 2 s gaps).
- :mod:`swarm.tracking.fleet`: leaderless agreement on fleet-wide worker ids from the track
  reports every robot shares (docs/association.md).
- :mod:`swarm.tracking.identify`: the two together for one robot: an anonymous frame in, the
  same frame keyed by fleet ids out, plus the report to share.

Nothing here imports Zenoh; the peer and the offline evaluation drive the same classes.
"""

from swarm.tracking.fleet import FleetConfig, FleetIds, TrackReport
from swarm.tracking.identify import RobotIdentity
from swarm.tracking.measure import PersonMeasurement, measure_persons
from swarm.tracking.tracker import PersonTracker, TrackerConfig

__all__ = [
    "FleetConfig",
    "FleetIds",
    "PersonMeasurement",
    "PersonTracker",
    "RobotIdentity",
    "TrackReport",
    "TrackerConfig",
    "measure_persons",
]
