"""The contact sheet of docs/figures/contact_sheet.png: every robot's view at every damage level.

Rows are the damage levels of the noise study (clean to nearly blind), columns the robots; each
tile is the image exactly as the pixel detector got it, with what the detector reported drawn
on it (workers red with their skeleton, objects cyan) and a caption saying whether the worker
was found, missed, or "reported" somewhere the worker is not (a false alarm: the caption checks
the reported box against the worker's true projected joints; the detector never sees those).
One frame of one seeded episode: by default the first frame after the start in which the
geometric detector sees the worker from the most robots, so that the sheet shows the worker
wherever a camera could.

``python -m sim_bridge.contact_sheet [--out PNG] [--seed K] [--frame N]``
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import cv2
import numpy as np

from sim_bridge.detector import project
from sim_bridge.frame_images import draw_detections
from sim_bridge.humans import HumanState
from sim_bridge.noise_study import level_damage
from sim_bridge.world import EXACT_WORLD, World
from swarm.observation import FrameObservation
from swarm.studies.noise import NOISE_LEVELS, NoiseLevel

log = logging.getLogger(__name__)

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "docs" / "figures" / "contact_sheet.png"
_CAPTION_PX = 18
_TITLE_PX = 26


def best_frame(scenario: int, robots: int, seed: int, frames: int = 300, skip: int = 20) -> int:
    """First frame (after ``skip``) in which the geometric detector sees worker 1 from the most
    robots."""
    w = World(scenario, robots, **EXACT_WORLD)
    w.reset(seed=seed)
    best, best_n = skip, -1
    for f in range(1, frames):
        wf = w.step()
        n = sum(1 in o.keypoints for o in wf.observations)
        if f >= skip and n > best_n:
            best, best_n = f, n
    return best


def _verdict(obs: FrameObservation, truth: HumanState) -> str:
    """found / missed / false alarm (a box that does not touch the worker's true joints)."""
    boxes = obs.boxes_px[(obs.classes == 0) & (obs.tracks == truth.id)]
    if len(boxes) == 0:
        return "missed"
    uv, depth = project(truth.keypoints, obs.pose, obs.camera)
    uv = uv[depth > 0.3]
    b = boxes[0]
    if len(uv) and uv[:, 0].max() >= b[0] and uv[:, 0].min() <= b[2] and \
            uv[:, 1].max() >= b[1] and uv[:, 1].min() <= b[3]:
        return "found"
    return "false alarm"


def make_contact_sheet(out: str | Path = DEFAULT_OUT,
                       levels: tuple[NoiseLevel, ...] = NOISE_LEVELS, scenario: int = 2,
                       robots: int = 4, seed: int = 1, frame: int | None = None) -> Path:
    """Render, damage, detect and draw the sheet; returns its path."""
    frame = best_frame(scenario, robots, seed) if frame is None else frame
    rows = []
    for lv in levels:
        w = World(scenario, robots, detector="pixels", degrade=level_damage(lv), **EXACT_WORLD)
        wf = w.reset(seed=seed)
        for _ in range(frame):
            wf = w.step()
        assert wf.images is not None
        tiles = []
        n_found = 0
        for obs, img in zip(wf.observations, wf.images, strict=True):
            tile = draw_detections(img, obs)
            verdict = _verdict(obs, wf.humans[0])
            n_found += verdict == "found"
            cap = np.full((_CAPTION_PX, tile.shape[1], 3), 255, np.uint8)
            cv2.putText(cap, f"{obs.robot}  worker {verdict}", (4, 13),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.42,
                        (0, 110, 0) if verdict == "found" else (0, 0, 200), 1, cv2.LINE_AA)
            tiles.append(cv2.copyMakeBorder(np.vstack([cap, tile]), 0, 2, 0, 2,
                                            cv2.BORDER_CONSTANT, value=(255, 255, 255)))
        row = np.hstack(tiles)
        head = np.full((_CAPTION_PX, row.shape[1], 3), 235, np.uint8)
        cv2.putText(head, f"{lv.name} (8-bit units): worker found by {n_found}/{robots} robots",
                    (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        rows.append(np.vstack([head, row]))
    sheet = np.vstack(rows)
    title = np.full((_TITLE_PX, sheet.shape[1], 3), 255, np.uint8)
    cv2.putText(title, f"Scenario {scenario}, seed {seed}, frame {frame}: what each robot's "
                f"camera delivers (columns) at four damage levels (rows), with the pixel "
                f"detector's output", (4, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1,
                cv2.LINE_AA)
    sheet = np.vstack([title, sheet])
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), sheet):
        raise OSError(f"could not write {out}")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Draw the camera contact sheet.")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--scenario", type=int, default=2)
    p.add_argument("--robots", type=int, default=4)
    p.add_argument("--frame", type=int, default=None)
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    path = make_contact_sheet(args.out, scenario=args.scenario, robots=args.robots,
                              seed=args.seed, frame=args.frame)
    log.info("contact sheet written to %s", path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
