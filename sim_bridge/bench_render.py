"""Speed of the camera path: rendering and pixel detection per robot-frame (``swarm bench``).

Four robots at 10 Hz leave 25 ms per robot-frame on one core for render plus detection (the
geometric world itself costs about 2 ms per robot-frame more). The images are rendered from a
seeded scenario-2 episode so that the scene is a real one (workers, furniture, other robots).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from sim_bridge.camera_rig import CameraRig
from sim_bridge.degrade import DegradeConfig
from sim_bridge.pixels.detector import PixelDetector
from sim_bridge.render import RenderConfig
from sim_bridge.robots import DEFAULT_CAMERA
from sim_bridge.world import World

BUDGET_US = 25_000.0
# One tick of the world at 10 Hz: every robot's render + detection must fit in it.
TICK_BUDGET_US = 100_000.0


def _stats(us: list[float]) -> dict[str, float]:
    a = np.asarray(us)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "mean": float(a.mean())}


def bench_render(frames: int = 50, robots: int = 4, scenario: int = 2, seed: int = 0,
                 render: RenderConfig | None = None) -> dict[str, Any]:
    """Microseconds per robot-frame for rendering and for pixel detection (p50, p99, mean);
    ``keeps_up`` says whether p50 of both together is within the 10 Hz, 4-robot budget;
    ``tick_us`` is the sum over the robots of one tick (what the sim bridge does in series
    every 100 ms), ``tick_keeps_up_p50`` / ``_p99`` compare it with the 100 ms tick."""
    w = World(scenario, robots)
    w.reset(seed=seed)
    rig = CameraRig(w.layout, w.obstacles, render or RenderConfig(), DegradeConfig(),
                    DEFAULT_CAMERA)
    rig.reset(np.random.SeedSequence(seed), robots)
    det = PixelDetector(num_humans_in_scene=w.num_humans)
    render_us, detect_us, total_us, tick_us = [], [], [], []
    for _ in range(frames):
        w.step()
        tick = 0.0
        states = [h.state() for h in w.humans]
        for r in w.robots:
            others = [o.footprint() for o in w.robots if o is not r]
            t0 = time.perf_counter_ns()
            view = rig.renderer.render(r.pose, states, others, rig.light)
            t1 = time.perf_counter_ns()
            det.detect(r.id, 0, 0.0, r.pose, rig.camera, view.image)
            t2 = time.perf_counter_ns()
            render_us.append((t1 - t0) / 1e3)
            detect_us.append((t2 - t1) / 1e3)
            total_us.append((t2 - t0) / 1e3)
            tick += (t2 - t0) / 1e3
        tick_us.append(tick)
    total = _stats(total_us)
    tick = _stats(tick_us)
    return {"robot_frames": len(total_us), "robots": robots,
            "image_px": [rig.camera.width_px, rig.camera.height_px],
            "render_us": _stats(render_us), "pixel_detect_us": _stats(detect_us),
            "total_us": total, "budget_us": BUDGET_US, "keeps_up": total["p50"] < BUDGET_US,
            # All robots' render + detection of one tick, one core, against the 100 ms tick.
            "tick_us": tick, "tick_budget_us": TICK_BUDGET_US,
            "tick_keeps_up_p50": tick["p50"] < TICK_BUDGET_US,
            "tick_keeps_up_p99": tick["p99"] < TICK_BUDGET_US}
