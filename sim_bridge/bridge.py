"""The sim bridge: the simulated world as its own Zenoh node, like a camera-and-detector node.

At 10 Hz wall clock it publishes, for every robot, that robot's FrameMsg on
``swarm/<fleet>/sim/<robot>/frame`` and the frame's TruthMsg on ``swarm/<fleet>/sim/truth``
(the frames first, ``frame_gap_ms`` apart, then the truth: scorers match by frame index). A user's
own detector replaces it by publishing the same messages. With ``ros2`` the frames go out as
ROS 2 topics in rmw_zenoh's layout instead (sim_bridge/ros2_camera.py, docs/ros2.md).

The world runs ``lookahead`` frames ahead of what is published so that each TruthMsg can carry
the labels of the next frames (``future``), which scoring a forecast needs; the published
stream itself is strictly causal (frame k's observations only).

This module imports codec and swarm, never peer. Its FrameObservation -> FrameMsg conversion
is its own small function; the peer's inverse lives in peer/frames.py; tests check that the
two round-trip.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from codec import (
    FrameMsg,
    TruthMsg,
    TruthView,
    alive_sub,
    encode_frame,
    encode_truth,
    frame_key,
    truth_key,
)
from codec.truth import HumanFields, ViewFields, truth_from_fields, truth_humans
from swarm.observation import FrameObservation

log = logging.getLogger("sim_bridge")

DEFAULT_LOOKAHEAD = 10


def frame_msg(obs: FrameObservation, ts: float | None = None) -> FrameMsg:
    """The wire message of one robot's observation (``ts``: publication time, unix s).

    Keypoints travel keyed by the row of their person detection: the observation keys them
    by that row's track id, which the row's ``tracks`` entry names.
    """
    return FrameMsg(**frame_fields(obs, ts))


def frame_fields(obs: FrameObservation, ts: float | None = None) -> dict[str, Any]:
    """FrameMsg's fields of one observation, of the wire's types: ``encode_frame(**fields)``
    is ``encode(frame_msg(obs, ts))``, the same bytes, after one quick check."""
    return {
        "robot": obs.robot,
        "frame": int(obs.frame),
        "ts": time.time() if ts is None else float(ts),
        "t": float(obs.t_s),
        "pose": np.asarray(obs.pose, dtype=np.float32),
        "cam": obs.camera.as_array(),
        "cls": np.asarray(obs.classes, dtype=np.int64),
        "box": np.asarray(obs.boxes_px, dtype=np.float32).reshape(-1, 4),
        "conf": np.clip(np.asarray(obs.confs, dtype=np.float32), 0.0, 1.0),
        "track": np.asarray(obs.tracks, dtype=np.int64),
        "color": np.clip(np.asarray(obs.colors, dtype=np.float32).reshape(-1, 3), 0.0, 1.0),
        "kp": keypoints_by_row(obs),
        "vis": float(np.clip(obs.visibility, 0.0, 1.0)),
    }


def keypoints_by_row(obs: FrameObservation) -> dict[int, np.ndarray]:
    """{row of a person detection: its (17, 3) keypoints}: the row whose track the keypoints
    are keyed by (the first such person row if a track repeats)."""
    out: dict[int, np.ndarray] = {}
    rows = np.flatnonzero(np.asarray(obs.classes) == 0)
    for key, kp in obs.keypoints.items():
        hit = rows[np.asarray(obs.tracks)[rows] == int(key)]
        if len(hit):
            out[int(hit[0])] = np.asarray(kp, dtype=np.float32)
        else:
            log.warning("%s frame %d: keypoints of track %s match no person row: dropped",
                        obs.robot, obs.frame, key)
    return dict(sorted(out.items()))


def truth_views(robots: list[str], det_truth: list[np.ndarray]) -> tuple[TruthView, ...]:
    """Per robot, the true worker of each person detection row (``WorldFrame.det_truth``)."""
    return tuple(TruthView(robot=r, det=d, human=h) for r, d, h in view_fields(robots, det_truth))


def view_fields(robots: list[str], det_truth: list[np.ndarray]) -> list[ViewFields]:
    """``truth_views``'s fields (robot, rows, true workers), of the wire's types."""
    views = []
    for robot, truth in zip(robots, det_truth, strict=True):
        rows = np.flatnonzero(np.asarray(truth) >= 0)
        views.append((robot, rows.astype(np.int64), np.asarray(truth, dtype=np.int64)[rows]))
    return views


def human_fields(humans: list, future: dict[int, list[int]] | None = None
                 ) -> list[HumanFields]:
    """Each HumanState's truth fields (id, pos, label, future labels), of the wire's types."""
    future = future or {}
    return [(int(h.id), np.asarray(h.xy, dtype=np.float32)[:2], int(h.label),
             np.asarray(future.get(int(h.id), []), dtype=np.int64)) for h in humans]


def truth_msg(frame: int, humans: list, future: dict[int, list[int]] | None = None,
              ts: float | None = None, views: tuple[TruthView, ...] = ()) -> TruthMsg:
    """Ground truth of one frame from the world's HumanState list (and the per-robot views
    of ``truth_views``)."""
    return TruthMsg(frame=int(frame), ts=time.time() if ts is None else float(ts),
                    humans=truth_humans(human_fields(humans, future)), views=tuple(views))


# Between two robots' frames of one tick (BridgeConfig.frame_gap_ms); at most MAX.
DEFAULT_FRAME_GAP_MS = 0.0
MAX_FRAME_GAP_MS = 20.0


@dataclass
class BridgeConfig:
    fleet: str = "default"
    scenario: int = 3
    robots: int = 4
    humans: int = 1
    seconds: float = 60.0
    seed: int = 0
    rate_hz: float = 10.0
    lookahead: int = DEFAULT_LOOKAHEAD
    layout: str = "default"
    # Wait (at most wait_s) for this many robot liveliness tokens before the first frame.
    wait_robots: int = 0
    wait_s: float = 30.0
    # What turns the world into detections, and the camera damage (docs/camera.md):
    # "geometric", "pixels" or "onnx:MODEL.onnx[,CLASSES.json]" (docs/detectors.md); blur and
    # noise only with an image detector; degrade_robots () = all.
    detector: str = "geometric"
    blur_kernel_px: int = 0
    noise_std_8bit: float = 0.0
    degrade_robots: tuple[str, ...] = ()
    # Write every robot's camera image of every save_every-th frame under this directory
    # (DIR/<robot>/frame_<n>.png), at most save_max images in all (disks do not fill).
    save_images_dir: str | None = None
    save_every: int = 10
    save_max: int = 1000
    # Identity and localisation (docs/world.md): frame-local person ids or the oracle worker
    # id; std of the reported pose's drifting error (m, deg); one colour for every worker.
    ids: str = "anonymous"
    pose_noise_m: float = 0.10
    pose_noise_deg: float = 2.0
    same_clothes: bool = False
    # Publish every robot's frame as ROS 2 messages in rmw_zenoh's layout instead of the
    # FrameMsg (sim_bridge/ros2_camera.py, docs/ros2.md), on this ROS domain.
    ros2: bool = False
    ros2_domain: int = 0
    # The robots' frames of one tick leave this far apart (robot i at tick + i x gap), as
    # separate cameras do, not all in the same instant: on one small host sixteen peers
    # woken at once share the CPU in slices and all finish late (docs/deploy.md, 16 robots).
    # Each frame's ts is still its own moment of sending; 0 sends them back to back. At most
    # half a tick in all (frame_gap_s).
    frame_gap_ms: float = DEFAULT_FRAME_GAP_MS

    def __post_init__(self) -> None:
        if not self.rate_hz > 0:  # (also NaN)
            raise ValueError(f"--rate must be > 0 frames per second, got {self.rate_hz}")
        if not 0 <= self.frame_gap_ms <= MAX_FRAME_GAP_MS:
            raise ValueError(f"--frame-gap-ms must be within 0..{MAX_FRAME_GAP_MS}, got "
                             f"{self.frame_gap_ms}")
        if not self.seconds > 0:
            raise ValueError(f"--seconds must be > 0, got {self.seconds}")
        if self.lookahead < 0:
            raise ValueError("lookahead must be >= 0")
        if not 0 <= int(self.ros2_domain) <= 232:
            raise ValueError(f"--ros2-domain must be within 0..232, got {self.ros2_domain}")
        if self.save_every < 1 or self.save_max < 0:
            raise ValueError("--save-every must be >= 1 and --save-max >= 0")
        self.degrade_robots = tuple(self.degrade_robots)
        self.episode_spec()  # validates detector and damage

    @property
    def frame_gap_s(self) -> float:
        """The gap in use: frame_gap_ms, narrowed so that a tick's frames leave within its
        first half (a fast clock or a large fleet)."""
        half_tick_s = 0.5 / self.rate_hz
        return min(self.frame_gap_ms / 1000.0, half_tick_s / max(1, self.robots - 1))

    def episode_spec(self):
        from sim_bridge.episodes import EpisodeSpec

        return EpisodeSpec(scenario=self.scenario, robots=self.robots, humans=self.humans,
                           seconds=self.seconds, layout=self.layout, detector=self.detector,
                           blur_kernel_px=self.blur_kernel_px,
                           noise_std_8bit=self.noise_std_8bit,
                           degrade_robots=self.degrade_robots, ids=self.ids,
                           pose_noise_m=self.pose_noise_m, pose_noise_deg=self.pose_noise_deg,
                           same_clothes=self.same_clothes)

    def world(self):
        """The world this bridge publishes (renders images when they are to be saved)."""
        return self.episode_spec().world(render_images=self.save_images_dir is not None)


class FrameSource:
    """The world stepped ahead by ``lookahead`` frames: yields (frame, obs list, humans,
    future labels per human) in order."""

    def __init__(self, world, seed: int, lookahead: int) -> None:
        self.world = world
        self.lookahead = lookahead
        self.buf: deque = deque()
        self.buf.append(world.reset(seed=seed))
        for _ in range(lookahead):
            self.buf.append(world.step())

    def next(self):
        wf = self.buf.popleft()
        self.buf.append(self.world.step())
        future: dict[int, list[int]] = {}
        for nxt in self.buf:
            for h in nxt.humans:
                future.setdefault(int(h.id), []).append(int(h.label))
        return wf, {h: v[: self.lookahead] for h, v in future.items()}


def wait_for_robots(session, fleet: str, n: int, timeout_s: float,
                    stop: threading.Event | None = None) -> list[str]:
    """Poll the liveliness tokens until ``n`` robots are alive (or the timeout passes)."""
    deadline = time.monotonic() + timeout_s
    alive: list[str] = []
    while True:
        alive = sorted({str(r.ok.key_expr).rsplit("/", 1)[-1]
                        for r in session.liveliness().get(alive_sub(fleet), timeout=1.0)
                        if r.ok is not None})
        if len(alive) >= n or time.monotonic() >= deadline or (stop and stop.is_set()):
            return alive
        if stop is not None:
            stop.wait(0.2)
        else:
            time.sleep(0.2)


# Longest wait for the alive robots' frame subscriptions to reach us, after their tokens.
MATCH_WAIT_S = 2.0


def wait_for_routes(pubs: list[Any], timeout_s: float, stop: threading.Event) -> bool:
    """Until every publisher in ``pubs`` has a matching subscriber (Zenoh's matching status),
    at most ``timeout_s``; True when they all have."""
    def matched(pub: Any) -> bool:
        status = getattr(pub, "matching_status", None)  # None: not a Zenoh publisher (tests)
        return status is None or bool(status.matching)

    deadline = time.monotonic() + timeout_s
    while True:
        missing = sum(not matched(p) for p in pubs)
        if not missing:
            return True
        if time.monotonic() >= deadline or stop.is_set():
            log.warning("sim: %d of %d robots' frame subscriptions not seen after %.1f s",
                        missing, len(pubs), timeout_s)
            return False
        stop.wait(0.01)


def put_with_source(pub: Any, payload: bytes, seq: int) -> None:
    """Publish with the publisher's id as source info: the robots follow one frame source
    by it, and ignore a frame index jump from anyone else (peer/follow.py)."""
    pid = getattr(pub, "id", None)
    if pid is None:  # not a Zenoh publisher (tests)
        pub.put(payload)
        return
    import zenoh

    pub.put(payload, source_info=zenoh.SourceInfo(pid, seq))


# A source this far behind its clock says so once (the host cannot carry the load).
LAG_WARN_S = 1.0


def paced_frames(n_frames: int, rate_hz: float, stop: threading.Event,
                 clock: Callable[[], float] = time.monotonic) -> Iterator[int]:
    """Frame indices 0 .. n_frames - 1, index k released at t0 + k / rate_hz (t0: the first
    call). Wall-clock pacing on an absolute schedule: no drift when a step runs long, and no
    frame skipped when the steps run long for good: the frames then go out as fast as the
    host allows, later than their schedule (logged once, at LAG_WARN_S behind). Ends early
    once ``stop`` is set. At the end it logs the rate it kept (a warning below 95 %)."""
    period = 1.0 / rate_hz
    t0 = clock()
    warned = False
    first = last = 0.0  # release times of the first and the latest frame
    released = 0
    try:
        for k in range(n_frames):
            if stop.is_set():
                return
            now = clock()
            delay = t0 + k * period - now
            if delay > 0 and stop.wait(delay):
                return
            if -delay >= LAG_WARN_S and not warned:
                warned = True
                log.warning("frame %d leaves %.1f s behind its %g Hz clock: this host cannot "
                            "keep the rate (the frames go on, later)", k, -delay, rate_hz)
            last = now + max(delay, 0.0)
            if not released:
                first = last
            released += 1
            yield k
    finally:
        if released > 1 and last > first:
            hz = (released - 1) / (last - first)
            log.log(logging.WARNING if hz < 0.95 * rate_hz else logging.INFO,
                    "%d frames in %.1f s: %.2f Hz against a %g Hz clock", released,
                    last - first, hz, rate_hz)


def run_bridge(session, cfg: BridgeConfig, stop: threading.Event | None = None,
               on_frame: Callable[[int], None] | None = None,
               robot_sessions: dict[str, Any] | None = None,
               on_truth: Callable[[TruthMsg], None] | None = None) -> int:
    """Publish ``cfg.seconds`` of the world at ``cfg.rate_hz``; returns the frames published.

    ``robot_sessions`` publishes the frames of the robots it names on their own session (a
    site's: each site's robots get their frames through their site's router, so a cut
    between sites does not cut a site off its cameras); the others and the truth go on
    ``session``. ``on_truth`` sees every published TruthMsg (a local log for scoring)."""
    robot_sessions = robot_sessions or {}
    stop = stop or threading.Event()
    world = cfg.world()
    log.info("sim: detector %s%s", cfg.detector,
             f", blur {cfg.blur_kernel_px} noise {cfg.noise_std_8bit:g} on "
             f"{list(cfg.degrade_robots) or 'every robot'}"
             if cfg.blur_kernel_px or cfg.noise_std_8bit else "")
    saver = ImageSaver(cfg.save_images_dir, cfg.save_every, cfg.save_max) \
        if cfg.save_images_dir is not None else None
    source = FrameSource(world, cfg.seed, cfg.lookahead)
    # express: each frame leaves at once instead of waiting to be batched with others.
    pubs = {r: robot_sessions.get(r, session).declare_publisher(frame_key(cfg.fleet, r),
                                                                 express=True)
            for r in world.robot_ids} if not cfg.ros2 else {}
    ros2 = None
    if cfg.ros2:
        from sim_bridge.ros2_camera import Ros2Cameras

        ros2 = Ros2Cameras(session, list(world.robot_ids), cfg.ros2_domain)
    truth_pub = session.declare_publisher(truth_key(cfg.fleet), express=True)
    if cfg.wait_robots > 0:
        alive = wait_for_robots(session, cfg.fleet, cfg.wait_robots, cfg.wait_s, stop)
        log.info("sim: %d robots alive %s", len(alive), alive)
        # A robot declares its subscriptions around its token: let them land before frame 0,
        # or its first frame may find no route yet (on a loaded host a fixed pause was not
        # always enough).
        wait_for_routes([pubs[r] for r in alive if r in pubs], MATCH_WAIT_S, stop)
    published = 0
    for k in paced_frames(round(cfg.seconds * cfg.rate_hz), cfg.rate_hz, stop):
        wf, future = source.next()
        # Build the messages first so that the robots' frames leave on time, frame_gap_s
        # apart; each frame's ts is taken just before its own encoding and publication.
        if ros2 is not None:
            for obs in wf.observations:
                ros2.publish(obs, k)
        else:
            fields = [frame_fields(obs, ts=0.0) for obs in wf.observations]
            t_tick, gap_s = time.monotonic(), cfg.frame_gap_s
            for i, f in enumerate(fields):
                if i and gap_s > 0:
                    wait = t_tick + i * gap_s - time.monotonic()
                    if wait > 0:
                        stop.wait(wait)
                f["ts"] = time.time()
                put_with_source(pubs[f["robot"]], encode_frame(**f), k)
        views = view_fields([o.robot for o in wf.observations], wf.det_truth)
        humans = human_fields(wf.humans, future)
        ts = time.time()
        truth_pub.put(encode_truth(frame=int(wf.frame), ts=ts, humans=humans, views=views))
        if on_truth is not None:
            on_truth(truth_from_fields(int(wf.frame), ts, humans, views))
        published += 1
        if saver is not None:
            saver.offer(wf)
        if on_frame is not None:
            on_frame(wf.frame)
    # Let the last frame leave the transmission queues before the session closes.
    stop.wait(0.3)
    for p in [*pubs.values(), truth_pub]:
        p.undeclare()
    if ros2 is not None:
        ros2.close()
    if saver is not None:
        log.info("sim: wrote %d camera images under %s", saver.written, cfg.save_images_dir)
    return published


class ImageSaver:
    """Saves every robot's image of every ``every``-th frame, at most ``max_images``."""

    def __init__(self, out_dir: str, every: int, max_images: int) -> None:
        self.out_dir, self.every, self.max_images = out_dir, every, max_images
        self.written = 0
        self.capped = False

    def offer(self, wf) -> None:
        from sim_bridge.frame_images import save_frame_images

        if wf.frame % self.every or wf.images is None:
            return
        if self.written + len(wf.images) > self.max_images:
            if not self.capped:
                log.warning("sim: %d images saved, the --save-max cap: no more",
                            self.written)
                self.capped = True
            return
        self.written += len(save_frame_images(wf, self.out_dir))
