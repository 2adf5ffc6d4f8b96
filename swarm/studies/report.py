"""docs/RESULTS.md from the studies' results: each table with the command that made it."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path

from swarm.studies.context import StudyResult

TITLES = {
    "robots": "Per-robot breakdown (Table 2) and the close stations (Figure 4)",
    "errors": "Where the errors are: seconds since the destination changed",
    "loss": "Packet loss",
    "count": "Robot count",
    "window": "Observation window",
    "frames": "Frames per window",
    "humans": "Several humans",
    "correlation": "Correlation of visibility and confidence with accuracy",
    "noise": "Camera sensor noise (sim-to-real)",
}


def write_results(results: Sequence[StudyResult], path: Path, command: str,
                  timings_s: dict[str, float]) -> Path:
    lines = ["# Results of the paper's studies", "",
             f"Made by `{command}` on {time.strftime('%Y-%m-%d')}. Every table gives our "
             "figure with the paper's in brackets where the paper reported one; the paper's "
             "simulator is not ours, so compare shapes, not digits. Seconds per study on this "
             "machine (2 shared cores; on-demand training included the first time): "
             + ", ".join(f"{k} {v:.0f}" for k, v in timings_s.items()) + ".", ""]
    for r in results:
        lines += [f"## {TITLES.get(r.name, r.name)}", "", f"`{r.command}`", "", r.markdown, ""]
        for fig in r.figures:
            rel = os.path.relpath(fig, path.parent)
            lines += [f"![{fig.stem}]({rel})", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    return path
