"""The pixel detector: same messages as the geometric one, honest recall, honest decline."""

import numpy as np
import pytest

from sim_bridge.bench_render import bench_render
from sim_bridge.degrade import DegradeConfig
from sim_bridge.episodes import EpisodeSpec, record_episode
from sim_bridge.frame_images import save_frame_images
from sim_bridge.pixels.detector import PixelDetector
from sim_bridge.render import RenderConfig, render_camera
from sim_bridge.robots import DEFAULT_CAMERA
from sim_bridge.world import EXACT_WORLD, World
from swarm.classes import NUM_KEYPOINTS, ObjectClass


def _run(frames, degrade=None, robots=4, seed=3):
    # Oracle ids, exact pose: detections are compared with the geometric ones by worker id.
    w = World(2, robots, detector="pixels", degrade=degrade, **EXACT_WORLD)
    w.reset(seed=seed)
    out = []
    for _ in range(frames):
        wf = w.step()
        out.append((wf, w.geometric_observations()))
    return out


@pytest.fixture(scope="module")
def clean_run():
    return _run(50)


def test_observations_are_well_formed(clean_run):
    for wf, _ in clean_run[:10]:
        assert wf.images is not None and len(wf.images) == 4
        for o, img in zip(wf.observations, wf.images, strict=True):
            assert img.shape == (o.camera.height_px, o.camera.width_px, 3)
            assert o.camera.width_px == 320
            assert 0.0 <= o.visibility <= 1.0
            assert np.all((o.confs > 0) & (o.confs < 1))
            assert np.all(o.boxes_px[:, 0] <= o.boxes_px[:, 2])
            assert np.all((o.colors >= 0) & (o.colors <= 1))
            people = o.classes == ObjectClass.HUMAN
            assert set(o.tracks[people]) == set(o.keypoints)
            assert np.all(o.tracks[~people] == -1)
            for kp in o.keypoints.values():
                assert kp.shape == (NUM_KEYPOINTS, 3)


def test_finds_the_worker_where_the_geometric_detector_does(clean_run):
    both = geo = 0
    for wf, geom in clean_run:
        for o, g in zip(wf.observations, geom, strict=True):
            if 1 in g.keypoints:
                geo += 1
                both += 1 in o.keypoints
    assert geo > 40
    assert both / geo >= 0.85


def test_detection_falls_as_the_noise_rises(clean_run):
    def rate(run):
        return np.mean([1 in o.keypoints for wf, _ in run for o in wf.observations])

    clean = rate(clean_run[:25])
    noisy = rate(_run(25, DegradeConfig(blur_kernel_px=3, noise_std_8bit=90.0)))
    blind = rate(_run(25, DegradeConfig(blur_kernel_px=3, noise_std_8bit=160.0)))
    assert clean > noisy > blind


def test_sees_nothing_in_an_empty_image():
    cam = render_camera(DEFAULT_CAMERA, RenderConfig())
    det = PixelDetector()
    for value in (0, 128):
        img = np.full((cam.height_px, cam.width_px, 3), value, np.uint8)
        obs = det.detect("r1", 0, 0.0, np.zeros(3), cam, img)
        assert len(obs.classes) == 0 and obs.visibility == 0.0
    with pytest.raises(ValueError):
        det.detect("r1", 0, 0.0, np.zeros(3), cam, np.zeros((10, 10, 3), np.uint8))


def test_episodes_record_the_image_camera_and_the_damage():
    spec = EpisodeSpec(scenario=2, robots=2, seconds=0.5, detector="pixels", blur_kernel_px=3,
                       noise_std_8bit=4.0)
    ep = record_episode(spec.world(), 1, spec.seconds)
    assert ep.camera[0, 4] == 320 and ep.camera[0, 5] == 240
    assert ep.meta["detector"] == "pixels" and ep.meta["noise"] == 4.0
    with pytest.raises(ValueError):
        EpisodeSpec(noise_std_8bit=5.0)
    with pytest.raises(ValueError):
        World(2, detector="yolo")


def test_save_frame_images(tmp_path, clean_run):
    wf = clean_run[0][0]
    paths = save_frame_images(wf, tmp_path, annotate=True)
    assert [p.parent.name for p in paths] == ["r1", "r2", "r3", "r4"]
    assert all(p.exists() and p.stat().st_size > 0 for p in paths)
    with pytest.raises(ValueError):
        save_frame_images(World(1).reset(seed=0), tmp_path)


def test_bench_reports_both_stages():
    b = bench_render(frames=1, robots=2)
    assert b["robot_frames"] == 2
    for k in ("render_us", "pixel_detect_us", "total_us"):
        assert b[k]["p50"] > 0
