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

from __future__ import annotations

import importlib
from typing import Any

# Loaded on first use (PEP 562): the assignment loads SciPy, and the command line imports
# swarm.tracking.naming to list its choices without paying for that.
_WHERE = {
    "FleetConfig": "swarm.tracking.fleet",
    "FleetIds": "swarm.tracking.fleet",
    "TrackReport": "swarm.tracking.fleet",
    "RobotIdentity": "swarm.tracking.identify",
    "PersonMeasurement": "swarm.tracking.measure",
    "PLACEMENTS": "swarm.tracking.measure",
    "Placement": "swarm.tracking.measure",
    "measure_persons": "swarm.tracking.measure",
    "PersonTracker": "swarm.tracking.tracker",
    "TrackerConfig": "swarm.tracking.tracker",
}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_WHERE[name]), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))
