"""Per-frame cost of the ONNX detector (``swarm bench --only onnx_detect_us``).

Times ``OnnxDetector.detect`` on the simulator's rendered camera images (a seeded scenario-2
episode), end to end and by stage: letterbox, the model, decoding (threshold, NMS, un-letterbox,
class map). Without a model of the user's own it generates ``graphs.conv_model``: a small
random conv net at YOLO's default 640 input with its 8400-anchor, 84-channel output, so that
pre- and post-processing run at their real size; the model stage of a real YOLOv8n / YOLO11n
(about 8.7 / 6.5 GFLOPs) costs far more, and ``model`` times one.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from sim_bridge.camera_rig import CameraRig
from sim_bridge.degrade import DegradeConfig
from sim_bridge.render import RenderConfig
from sim_bridge.robots import DEFAULT_CAMERA
from sim_bridge.world import World
from sim_bridge.yolo.decode import decode, letterbox
from sim_bridge.yolo.detector import OnnxDetector, OnnxDetectorConfig
from sim_bridge.yolo.model import open_model
from swarm.bench import percentiles_us
from swarm.observation import CameraModel


def _percentiles_ns(ns: list[int]) -> dict[str, float]:
    """swarm.bench's p50 / p99 / mean in microseconds, of perf_counter_ns durations."""
    return percentiles_us([n * 1e-9 for n in ns])


def _images(frames: int, robots: int, seed: int) -> tuple[list[np.ndarray], CameraModel]:
    w = World(2, robots)
    w.reset(seed=seed)
    rig = CameraRig(w.layout, w.obstacles, RenderConfig(), DegradeConfig(), DEFAULT_CAMERA)
    rig.reset(np.random.SeedSequence(seed), robots)
    out = []
    for _ in range(frames):
        w.step()
        out.extend(rig.capture(w.robots, [h.state() for h in w.humans]).images)
    return out, rig.camera


# Share of anchors of the generated model above 0.5 on a scene image: ~40 of 8400 candidates,
# the order of a trained model's before NMS.
CANDIDATE_SHARE = 0.005


def _generated(tmp: Path, input_px: int, seed: int, image: np.ndarray) -> Path:
    """``conv_model`` with its class bias set so that :data:`CANDIDATE_SHARE` of the anchors
    score above 0.5 on ``image`` (a random net's raw scores all sit near 0.5)."""
    from sim_bridge.yolo.graphs import conv_model, save

    probe = open_model(save(conv_model(input_px=input_px, seed=seed), tmp / "probe.onnx"))
    s = probe.run(letterbox(image, probe.input_hw)[0])[4:4 + probe.num_classes]
    z = np.log(np.clip(s, 1e-6, 1 - 1e-6) / np.clip(1 - s, 1e-6, None)).max(axis=0)
    bias = -float(np.quantile(z, 1.0 - CANDIDATE_SHARE))
    return save(conv_model(input_px=input_px, seed=seed, class_bias=bias), tmp / "bench.onnx")


def bench_onnx(model: str | Path | None = None, classes: str | Path | None = None,
               frames: int = 20, robots: int = 2, seed: int = 0, input_px: int = 640,
               warmup: int = 3, threads: int = 1) -> dict[str, Any]:
    """Microseconds per image: ``p50`` / ``p99`` / ``mean`` of ``detect``, ``stages``."""
    with tempfile.TemporaryDirectory() as tmp:
        source = str(model) if model is not None else f"generated conv_model({input_px})"
        images, cam = _images(frames, robots, seed)
        if model is None:
            model = _generated(Path(tmp), input_px, seed, images[0])
        det = OnnxDetector(model, classes, 1, OnnxDetectorConfig(threads=threads))
    h, w = images[0].shape[:2]
    for img in images[:warmup]:
        det.detect("r1", 0, 0.0, np.zeros(3), cam, img)
    m, cfg = det.model, det.cfg
    total, pre, run, post, found, kept = [], [], [], [], [], []
    for img in images:
        t0 = time.perf_counter_ns()
        obs = det.detect("r1", 0, 0.0, np.zeros(3), cam, img)
        t1 = time.perf_counter_ns()
        x, lb = letterbox(img, m.input_hw)
        t2 = time.perf_counter_ns()
        raw = m.run(x)
        t3 = time.perf_counter_ns()
        d = decode(raw, m.num_classes, m.task == "pose", lb, (w, h), cfg.conf_threshold,
                   cfg.iou_threshold, cfg.max_detections)
        t4 = time.perf_counter_ns()
        total.append(t1 - t0)
        pre.append(t2 - t1)
        run.append(t3 - t2)
        post.append(t4 - t3)
        found.append(len(obs.classes))
        kept.append(len(d.scores))
    res: dict[str, Any] = _percentiles_ns(total)
    res["stages"] = {"letterbox": _percentiles_ns(pre), "model": _percentiles_ns(run),
                     "decode_nms": _percentiles_ns(post)}
    res.update(model=source, task=m.task, input_px=list(m.input_hw), classes=m.num_classes,
               image_px=[w, h], images=len(images), threads=threads,
               # After NMS, before and after the class map.
               kept_per_image=float(np.mean(kept)), detections_per_image=float(np.mean(found)))
    return res
