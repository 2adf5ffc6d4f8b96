"""What the bridge publishes per tick is what the plain, fully validated path gives.

The bridge takes the quick routes (codec.encode_frame / encode_truth, one line-of-sight pass
per camera that tests only the candidate ray/edge pairs); these tests hold them to the plain
ones: the messages built and validated field by field then encoded, and the dense ray cast.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from codec import decode_sample, encode, frame_key, truth_key
from sim_bridge.bridge import (
    BridgeConfig,
    FrameSource,
    frame_msg,
    run_bridge,
    truth_msg,
    truth_views,
)
from sim_bridge.occlusion import Occluders, line_of_sight
from tests.peer.fakes import RecordingSession
from tests.sim_bridge.worlds import stepped_world

TS = 1_766_000_000.25


def test_published_payloads_are_the_plain_messages_encoded(monkeypatch):
    cfg = BridgeConfig(robots=16, humans=3, seconds=0.012, rate_hz=1000.0, seed=7, lookahead=3)
    monkeypatch.setattr(time, "time", lambda: TS)
    session = RecordingSession()
    assert run_bridge(session, cfg, threading.Event()) == 12
    # The plain path on a world of its own: FrameMsg / TruthMsg built and validated, encoded.
    world = cfg.world()
    source = FrameSource(world, cfg.seed, cfg.lookahead)
    expected = []
    for _ in range(12):
        wf, future = source.next()
        expected += [(frame_key(cfg.fleet, o.robot), encode(frame_msg(o, ts=TS)))
                     for o in wf.observations]
        views = truth_views([o.robot for o in wf.observations], wf.det_truth)
        expected.append((truth_key(cfg.fleet),
                         encode(truth_msg(wf.frame, wf.humans, future, ts=TS, views=views))))
    assert len(session.sent) == len(expected) == 12 * 17
    assert session.sent == expected
    people = 0
    for key, payload in session.sent:  # the wire is valid: the strict decoders take it
        msg = decode_sample(key, payload)
        people += int((getattr(msg, "cls", np.zeros(0)) == 0).sum())
    assert people > 0  # the run saw workers: keypoints, anonymous ids and views were encoded


def _dense_line_of_sight(eye, points, point_owners, occ, exclude_owner=None):
    """The reference: every test on every ray/edge pair."""
    if exclude_owner is not None:
        keep = occ.owners != exclude_owner
        occ = Occluders(occ.edges[keep], occ.tops_m[keep], occ.owners[keep])
    if len(occ.edges) == 0 or len(points) == 0:
        return np.ones(len(points), dtype=bool)
    o = eye[:2]
    d = points[:, :2] - o
    a = occ.edges[:, 0]
    e = occ.edges[:, 1] - a
    denom = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    ao = a[None, :, :] - o[None, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ao[..., 0] * e[None, :, 1] - ao[..., 1] * e[None, :, 0]) / denom
        u = (ao[..., 0] * d[:, None, 1] - ao[..., 1] * d[:, None, 0]) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 1e-6) & (t < 1.0 - 1e-6) & (u >= 0.0) & (u <= 1.0)
    ray_z = eye[2] + t * (points[:, None, 2] - eye[2])
    hit &= ray_z < occ.tops_m[None, :]
    hit &= occ.owners[None, :] != point_owners[:, None]
    return ~hit.any(axis=1)


@pytest.mark.parametrize("seed", range(6))
def test_line_of_sight_is_the_dense_ray_cast(seed):
    rng = np.random.default_rng(seed)
    # Squares on a 10 m floor, some shared corners and collinear edges (grid-snapped), owners
    # 0..4; the eye sometimes on an edge's line, points sometimes on an edge or a corner.
    polys = [np.round(rng.uniform(0, 10, 2) * 2) / 2 + np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
             * rng.choice([0.5, 1.0]) for _ in range(12)]
    occ = Occluders.from_polygons(polys, list(rng.uniform(0.5, 2.0, 12)),
                                  list(rng.integers(0, 5, 12)))
    eye = np.array([*np.round(rng.uniform(0, 10, 2) * 2) / 2, 1.4])
    pts = np.column_stack([rng.uniform(-1, 11, (300, 2)), rng.uniform(0, 2.5, 300)])
    pts[:40, :2] = occ.edges[rng.integers(0, len(occ.edges), 40), rng.integers(0, 2, 40)]
    pts[40:60, :2] = eye[:2]
    owners = rng.integers(-1, 5, 300)
    for exclude in (None, 3):
        got = line_of_sight(eye, pts, owners, occ, exclude)
        want = _dense_line_of_sight(eye, pts, owners, occ, exclude)
        np.testing.assert_array_equal(got, want)
    assert 0 < line_of_sight(eye, pts, owners, occ).sum() < len(pts)


def test_line_of_sight_on_the_worlds_own_scenes():
    world, _ = stepped_world(seed=3, steps=5)
    states = world._last_states
    dynamic = Occluders.from_polygons(
        [r.footprint() for r in world.robots],
        [1.2] * len(world.robots), [2000 + i for i in range(len(world.robots))])
    occ = world.static_occluders.concat(dynamic)
    pts = world.detector.scene_points(states)
    body = (len(pts) - len(world.detector.obj_owners)) // len(states)  # points per worker
    owners = np.concatenate([world.detector.obj_owners,
                             np.repeat([1000 + s.id for s in states], body)])
    blocked = 0
    for i, r in enumerate(world.robots):
        eye = np.array([*r.pose[:2], r.camera.mount_height_m])
        got = line_of_sight(eye, pts, owners, occ, 2000 + i)
        np.testing.assert_array_equal(got, _dense_line_of_sight(eye, pts, owners, occ, 2000 + i))
        blocked += int((~got).sum())
    assert blocked > 0


def test_the_tick_bench_runs_the_bridge_and_counts_its_payloads():
    from sim_bridge.bench_tick import bench_tick
    from swarm_cli.cmd_bench import MEASUREMENTS

    assert "sim_tick_us" in MEASUREMENTS
    r = bench_tick(frames=4, robots=2, humans=1)
    assert r["ticks"] == 4 and r["robots"] == 2
    assert r["p50"] > 0 and r["wall_us"]["p50"] > 0
    # Two frames and a truth per tick, each at least a header.
    assert r["payload_bytes_per_tick"] > 3 * 40


def test_a_ticks_frames_leave_a_gap_apart_each_stamped_when_it_leaves():
    cfg = BridgeConfig(robots=4, humans=1, seconds=0.2, rate_hz=10.0, seed=3, lookahead=0,
                       frame_gap_ms=5.0)
    session = RecordingSession()
    assert run_bridge(session, cfg, threading.Event()) == 2
    frames = [decode_sample(k, p) for k, p in session.sent if k != truth_key(cfg.fleet)]
    for tick in (0, 1):
        ts = sorted(m.ts for m in frames if m.frame == tick)
        assert len(ts) == 4
        # Robot i leaves at the tick's start + i x 5 ms (a schedule, not a sleep after each:
        # one late put does not push the rest), each with its own ts.
        offsets = np.array(ts) - ts[0]
        assert (offsets >= np.arange(4) * 0.005 - 0.0005).all()
        assert offsets[-1] < 0.05


def test_the_gap_shrinks_to_fit_half_a_tick_and_zero_sends_back_to_back():
    assert BridgeConfig(robots=16, frame_gap_ms=2.0).frame_gap_s == pytest.approx(0.002)
    assert BridgeConfig(robots=16, rate_hz=1000.0, frame_gap_ms=2.0).frame_gap_s == pytest.approx(
        0.0005 / 15)
    assert BridgeConfig(robots=1, frame_gap_ms=2.0).frame_gap_s == pytest.approx(0.002)
    assert BridgeConfig(robots=16).frame_gap_s == 0.0  # the sim default: back to back
    assert BridgeConfig(robots=16, frame_gap_ms=0.0).frame_gap_s == 0.0
    for bad in (-1.0, 21.0, float("nan")):
        with pytest.raises(ValueError, match="frame-gap-ms"):
            BridgeConfig(frame_gap_ms=bad)


def test_the_demo_spaces_the_frames_only_when_the_host_is_crowded():
    from peer.launch import LocalSwarm
    from swarm_cli.camera_args import camera_options
    from swarm_cli.cmd_demo import demo_frame_gap_ms, swarm_spec
    from swarm_cli.main import build_parser

    assert demo_frame_gap_ms(4, cores=2) == 0.0
    assert demo_frame_gap_ms(5, cores=2) == demo_frame_gap_ms(16, cores=2) == 2.0
    assert demo_frame_gap_ms(16, cores=8) == 0.0
    argv = ["demo", "--robots", "16"]
    args = build_parser(argv).parse_args(argv)
    sim = LocalSwarm(swarm_spec(args, camera_options(args), None)).sim_argv()
    gap = float(sim[sim.index("--frame-gap-ms") + 1])
    assert gap == demo_frame_gap_ms(16)
    sim_argv = sim[sim.index("sim"):]
    assert build_parser(sim_argv).parse_args(sim_argv).frame_gap_ms == gap
