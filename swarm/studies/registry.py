"""The studies in the order ``swarm eval all`` runs them: adding one is one entry here."""

from __future__ import annotations

from collections.abc import Callable

from swarm.studies import correlation, count, crowd, errors, humans, loss, robots, sweep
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
}
