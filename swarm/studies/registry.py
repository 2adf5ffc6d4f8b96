"""The studies in the order ``swarm eval all`` runs them: adding one is one entry here.

``OWN_COMMAND``: studies of ``STUDIES`` with a command of their own (``swarm eval noise`` has
options the others do not). ``ON_REQUEST``: studies never in ``eval all`` (too long), each run
by its own command with its config and simulator source (``swarm eval ceiling``).
"""

from __future__ import annotations

from collections.abc import Callable

from swarm.studies import (
    ceiling,
    correlation,
    count,
    crowd,
    errors,
    humans,
    loss,
    noise,
    robots,
    sweep,
)
from swarm.studies.context import StudyContext, StudyResult

Study = Callable[[StudyContext], StudyResult]

STUDIES: dict[str, Study] = {
    "robots": robots.run,
    "errors": errors.run,
    # Before loss: its larger episode sets then also serve the loss study's smaller one.
    "correlation": correlation.run,
    "loss": loss.run,
    "count": count.run,
    "window": sweep.run_window,
    "frames": sweep.run_frames,
    "humans": humans.run,
    "crowd": crowd.run,
    # Last: it renders camera images (``--skip-noise`` leaves it out).
    "noise": noise.run,
}
OWN_COMMAND = frozenset({"noise"})
ON_REQUEST: dict[str, Callable[..., object]] = {"ceiling": ceiling.run_ceiling}
