"""Fitting the pixel detector on rendered frames, with the renderer's own ground truth.

``python -m sim_bridge.pixels.fit [--out PATH]`` runs the simulated hall on its own seeds (far
from any evaluation seed), renders every robot's view with its label and instance maps, and fits

1. the colour table (``colour_model.fit_lut``) on clean renders;
2. the object classifier on the candidates the detector itself finds, each labelled with the
   class of the object most of its pixels belong to (0 when it is a robot, a rack, a person,
   or a mere fragment: less than a quarter of what the image shows of that object);
3. the keypoint CNN on the crops the detector itself cuts, with the projected 3D joints as
   targets and, per joint, whether the image shows it (the worker's own pixels at the joint,
   the face's skin for nose and eyes).

4. the figure verifier on every figure the detector proposes: a worker when most of its pixels
   are that worker's, else a cloud of coloured noise or furniture.

Like a detector trained with augmentation, part of the training views are damaged by a random
blur and noise drawn from wide ranges (``FitConfig``), so that the networks learn to say "not an
object" to noise rather than to see crates in it. The detector is never told the damage.
"""

from __future__ import annotations

import argparse
import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim_bridge.camera_rig import CameraRig
from sim_bridge.degrade import DegradeConfig, degrade
from sim_bridge.detector import project
from sim_bridge.humans import HumanState
from sim_bridge.pixels.colour_model import BINS, accumulate, fit_lut
from sim_bridge.pixels.components import NUM_FEATURES
from sim_bridge.pixels.detector import PixelDetector
from sim_bridge.pixels.model import DEFAULT_MODEL_PATH, PixelModel
from sim_bridge.pixels.nets import KP_CHANNELS, KP_CROP_PX
from sim_bridge.pixels.people import NUM_PERSON_FEATURES
from sim_bridge.pixels.pose import person_crop, person_window, pixels_to_targets
from sim_bridge.render import RenderConfig, RenderedView, palette
from sim_bridge.world import World
from swarm.classes import NUM_CLASSES, NUM_KEYPOINTS

log = logging.getLogger(__name__)

# Humans per fitting episode, cycled: mostly one worker, some crowds so that the first six
# clothing colours are seen. White and black coveralls (workers 7 and 8) are left out: they are
# the colours of the CNC machine and of chairs, computers and hair, and a colour model that
# learnt them would see workers in furniture (docs/camera.md).
_HUMANS = (1, 2, 1, 3, 1, 6, 1, 2)
# A candidate with less than this share of what the image shows of its object is a fragment.
FRAGMENT_SHARE = 0.25


@dataclass(frozen=True)
class FitConfig:
    episodes: int = 16
    seconds_per_episode: float = 24.0
    # Render every n-th frame (neighbouring frames are nearly the same picture).
    frame_step: int = 3
    seed: int = 900_000
    # Shares of the training views given a mild (noise std up to 10) and a heavy (10 to
    # ``max_augment_noise_8bit``) random blur and noise; the rest stay clean.
    mild_share: float = 0.2
    heavy_share: float = 0.3
    max_augment_noise_8bit: float = 90.0
    render: RenderConfig = field(default_factory=RenderConfig)
    # Passes over the candidates; large sets need fewer.
    object_epochs: int = 80
    keypoint_epochs: int = 40

    def __post_init__(self) -> None:
        if self.episodes < 1 or self.seconds_per_episode <= 0 or self.frame_step < 1:
            raise ValueError("episodes, seconds_per_episode and frame_step must be positive")
        if not (self.mild_share >= 0.0 and self.heavy_share >= 0.0 and
                self.mild_share + self.heavy_share <= 1.0):
            raise ValueError("mild_share and heavy_share must be >= 0 and sum to <= 1")


@dataclass
class _View:
    view: RenderedView
    pose: np.ndarray
    humans: list[HumanState]
    world: World


def _views(cfg: FitConfig, frame_step: int) -> Iterator[_View]:
    seeds = np.random.SeedSequence(cfg.seed).spawn(cfg.episodes)
    for e, ss in enumerate(seeds):
        w = World(1 + e % 3, 4, _HUMANS[e % len(_HUMANS)])
        world_seed = int(ss.generate_state(1)[0])
        w.reset(seed=world_seed)
        rig = CameraRig(w.layout, w.obstacles, cfg.render, DegradeConfig(), w.robots[0].camera)
        rig.reset(ss, w.num_robots)
        for f in range(round(cfg.seconds_per_episode * 10)):
            w.step()
            if f % frame_step:
                continue
            states = [h.state() for h in w.humans]
            cap = rig.capture(w.robots, states, with_labels=True)
            for r, v in zip(w.robots, cap.views, strict=True):
                yield _View(v, r.pose, states, w)


def fit_colours(cfg: FitConfig) -> np.ndarray:
    counts = np.zeros((BINS, palette.NUM_LABELS), np.int64)
    for v in _views(cfg, cfg.frame_step * 2):
        accumulate(counts, v.view.image, v.view.labels)
    return fit_lut(counts)


def collect(cfg: FitConfig, detector: PixelDetector) -> dict[str, np.ndarray]:
    """Object candidates and keypoint crops found by ``detector``, with ground truth."""
    rng = np.random.default_rng(cfg.seed + 1)
    feats, classes, crops, kp_t, kp_v, pfeats, is_person = [], [], [], [], [], [], []
    for v in _views(cfg, cfg.frame_step):
        img = v.view.image
        u = rng.random()
        noise = 0.0
        if u < cfg.mild_share + cfg.heavy_share:
            noise = rng.uniform(0, 10) if u < cfg.mild_share else \
                rng.uniform(10, cfg.max_augment_noise_8bit)
            dmg = DegradeConfig(blur_kernel_px=int(rng.choice([0, 3, 5])),
                                noise_std_8bit=float(noise))
            img = degrade(img, dmg, rng)
        a = detector.analyse(img, v.view.camera)
        inst, keys = v.view.instances, v.view.instance_keys
        objects = v.world.layout.objects
        # Objects are found at half resolution: score them on the instance map sampled alike.
        inst_half = inst[1::2, 1::2]
        shown = np.bincount(inst_half.ravel(), minlength=256)
        for comp, f in zip(a.components, a.features, strict=True):
            votes = np.bincount(inst_half[comp.pixels], minlength=256)
            top = int(np.argmax(votes))
            key = keys[top - 1] if 0 < top <= len(keys) else ("none", -1)
            whole = votes[top] >= FRAGMENT_SHARE * shown[top]
            feats.append(f)
            classes.append(int(objects[key[1]].cls) if key[0] == "object" and whole else 0)
        for p, pf in zip(a.candidates, a.person_features, strict=True):
            truth = next((h for h in v.humans if h.id == p.human_id), None)
            hi = keys.index(("human", p.human_id)) + 1 if ("human", p.human_id) in keys else -1
            ys, xs = np.nonzero(p.mask)
            own = float(np.mean(inst[ys + int(p.box[1]), xs + int(p.box[0])] == hi))
            pfeats.append(pf)
            is_person.append(int(truth is not None and own >= 0.5))
            # Keypoints are learnt from clean and mildly damaged crops only.
            if not is_person[-1] or noise > 10.0:
                continue
            uv, depth = project(truth.keypoints, v.pose, v.view.camera)
            if np.any(depth < 0.3):
                continue
            win = person_window(p.box)
            crops.append(person_crop(a.labels, a.gray, p.human_id, win))
            kp_t.append(pixels_to_targets(uv, win))
            kp_v.append(_joint_visible(uv, inst, v.view.labels, hi))
    return {"feats": np.asarray(feats, np.float32).reshape(-1, NUM_FEATURES),
            "classes": np.asarray(classes, np.int64),
            "crops": np.asarray(crops, np.float32).reshape(-1, KP_CHANNELS, KP_CROP_PX,
                                                            KP_CROP_PX),
            "kp_targets": np.asarray(kp_t, np.float32).reshape(-1, 2 * NUM_KEYPOINTS),
            "kp_visible": np.asarray(kp_v, np.float32).reshape(-1, NUM_KEYPOINTS),
            "person_feats": np.asarray(pfeats, np.float32).reshape(-1, NUM_PERSON_FEATURES),
            "is_person": np.asarray(is_person, np.int64)}


def _joint_visible(uv: np.ndarray, inst: np.ndarray, labels: np.ndarray, hi: int) -> np.ndarray:
    H, W = inst.shape
    vis = np.zeros(NUM_KEYPOINTS, np.float32)
    for k in range(NUM_KEYPOINTS):
        u, v = round(float(uv[k, 0])), round(float(uv[k, 1]))
        if not (0 <= u < W and 0 <= v < H):
            continue
        ys, xs = slice(max(0, v - 1), v + 2), slice(max(0, u - 1), u + 2)
        own = inst[ys, xs] == hi
        if k <= 2:
            own &= labels[ys, xs] == palette.SKIN
        vis[k] = float(own.any())
    return vis


def train_classifier(feats: np.ndarray, classes: np.ndarray, outputs: int, hidden: int,
                     epochs: int, seed: int, name: str) -> tuple[np.ndarray, np.ndarray, list]:
    """A 2-hidden-layer MLP by cross-entropy; returns feature mean, std and the layers."""
    import torch
    from torch import nn

    torch.manual_seed(seed)
    mean = feats.mean(axis=0)
    std = feats.std(axis=0) + 1e-3
    x = torch.from_numpy((feats - mean) / std)
    y = torch.from_numpy(classes)
    net = nn.Sequential(nn.Linear(feats.shape[1], hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                        nn.ReLU(), nn.Linear(hidden, outputs))
    opt = torch.optim.Adam(net.parameters(), lr=3e-3, weight_decay=1e-4)
    loss_fn = nn.CrossEntropyLoss()
    n = len(x)
    for ep in range(epochs):
        perm = torch.randperm(n)
        for start in range(0, n, 1024):
            idx = perm[start:start + 1024]
            opt.zero_grad()
            loss = loss_fn(net(x[idx]), y[idx])
            loss.backward()
            opt.step()
        if ep % 100 == 0 or ep == epochs - 1:
            with torch.no_grad():
                acc = float((net(x).argmax(1) == y).float().mean())
            log.info("%s epoch %d loss %.3f train accuracy %.3f", name, ep, float(loss), acc)
    layers = [(m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy())
              for m in net if isinstance(m, nn.Linear)]
    return mean.astype(np.float32), std.astype(np.float32), layers


def train_keypoint_net(crops: np.ndarray, targets: np.ndarray, visible: np.ndarray,
                       epochs: int, seed: int) -> tuple[list, list]:
    import torch
    from torch import nn

    torch.manual_seed(seed)
    convs = [nn.Conv2d(KP_CHANNELS, 16, 3, padding=1), nn.Conv2d(16, 32, 3, padding=1),
             nn.Conv2d(32, 64, 3, padding=1)]
    feat = nn.Sequential(convs[0], nn.ReLU(), nn.MaxPool2d(2), convs[1], nn.ReLU(),
                         nn.MaxPool2d(2), convs[2], nn.ReLU(), nn.MaxPool2d(2), nn.Flatten())
    head = nn.Sequential(nn.Linear(64 * 4 * 4, 128), nn.ReLU(),
                         nn.Linear(128, 3 * NUM_KEYPOINTS))
    net = nn.Sequential(feat, head)
    opt = torch.optim.Adam(net.parameters(), lr=2e-3)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, epochs)
    x, t, v = (torch.from_numpy(a) for a in (crops, targets, visible))
    bce = nn.BCEWithLogitsLoss()
    n = len(x)
    for ep in range(epochs):
        perm = torch.randperm(n)
        for start in range(0, n, 128):
            idx = perm[start:start + 128]
            out = net(x[idx])
            loss = nn.functional.smooth_l1_loss(out[:, :34], t[idx], beta=0.02) * 10.0 + \
                0.3 * bce(out[:, 34:], v[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
        sched.step()
        if ep % 5 == 0 or ep == epochs - 1:
            with torch.no_grad():
                out = net(x[:2000])
                err = float((out[:, :34] - t[:2000]).abs().mean())
            log.info("keypoint net epoch %d loss %.4f mean abs error %.4f (crop units)", ep,
                     float(loss), err)
    conv_w = [(c.weight.detach().numpy().copy(), c.bias.detach().numpy().copy()) for c in convs]
    head_w = [(m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy())
              for m in head if isinstance(m, nn.Linear)]
    return conv_w, head_w


def fit_pixel_model(cfg: FitConfig | None = None, out: str | Path | None = DEFAULT_MODEL_PATH
                    ) -> PixelModel:
    """Fit every part of the pixel detector; saves to ``out`` unless it is None."""
    import torch

    cfg = cfg or FitConfig()
    torch.set_num_threads(1)
    t0 = time.time()
    lut = fit_colours(cfg)
    log.info("colour table fitted in %.0f s", time.time() - t0)
    # The classifier and the keypoint net learn on what the detector itself proposes, so they
    # are fitted with a detector that has the final colour table and placeholder heads.
    stub = PixelModel(lut=lut, feat_mean=np.zeros(NUM_FEATURES, np.float32),
                      feat_std=np.ones(NUM_FEATURES, np.float32), object_mlp=[],
                      person_mean=np.zeros(NUM_PERSON_FEATURES, np.float32),
                      person_std=np.ones(NUM_PERSON_FEATURES, np.float32), person_mlp=[],
                      kp_convs=[], kp_head=[])
    data = collect(cfg, PixelDetector(stub))
    log.info("collected %d candidates, %d figures (%d workers) in %.0f s",
             len(data["classes"]), len(data["is_person"]), int(data["is_person"].sum()),
             time.time() - t0)
    mean, std, obj = train_classifier(data["feats"], data["classes"], NUM_CLASSES, 64,
                                      cfg.object_epochs, cfg.seed, "object classifier")
    pmean, pstd, per = train_classifier(data["person_feats"], data["is_person"], 2, 32,
                                        cfg.object_epochs, cfg.seed, "figure verifier")
    convs, head = train_keypoint_net(data["crops"], data["kp_targets"], data["kp_visible"],
                                     cfg.keypoint_epochs, cfg.seed)
    model = PixelModel(lut=lut, feat_mean=mean, feat_std=std, object_mlp=obj,
                       person_mean=pmean, person_std=pstd, person_mlp=per, kp_convs=convs,
                       kp_head=head, meta={
                           "fit_seed": cfg.seed, "episodes": cfg.episodes,
                           "render": [cfg.render.width_px, cfg.render.height_px],
                           "candidates": len(data["classes"]), "crops": len(data["crops"]),
                           "figures": len(data["is_person"]),
                           "workers": int(data["is_person"].sum())})
    if out is not None:
        log.info("pixel detector model written to %s (%.0f s)", model.save(out), time.time() - t0)
    return model


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Fit the pixel detector on rendered frames.")
    p.add_argument("--out", type=Path, default=DEFAULT_MODEL_PATH)
    p.add_argument("--episodes", type=int, default=FitConfig.episodes)
    p.add_argument("--seconds", type=float, default=FitConfig.seconds_per_episode)
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    fit_pixel_model(FitConfig(episodes=args.episodes, seconds_per_episode=args.seconds),
                    args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
