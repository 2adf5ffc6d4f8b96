"""Who is who without the simulator's help: per-robot tracking and fleet-wide worker ids.

- :mod:`swarm.tracking.measure`: a frame's person detections as world-frame floor points with
  an uncertainty and an appearance descriptor, through the robot's own (noisy) pose.
- :mod:`swarm.tracking.tracker`: a constant-velocity multi-person tracker over one robot's
  detections (Kalman filter per track, Hungarian assignment, births, deaths, 2 s gaps).
- :mod:`swarm.tracking.replica`: fleet-wide worker ids from a fleet tracker that every robot
  runs over the track reports all robots share (the default naming, docs/association.md).
- :mod:`swarm.tracking.fleet`: the naming rules over each robot's own tracks and the others'
  reports (``--naming rules``, for ablation), and the report itself.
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
