"""Rendered camera images: size and intrinsics, determinism, projection, occlusion, damage."""

import numpy as np
import pytest

from sim_bridge.degrade import DegradeConfig, degrade
from sim_bridge.detector import project
from sim_bridge.humans import HumanState
from sim_bridge.layout import load_layout
from sim_bridge.render import Lighting, RenderConfig, Renderer, render_camera
from sim_bridge.robots import DEFAULT_CAMERA
from sim_bridge.skeleton import Posture, world_keypoints
from sim_bridge.world import World


def _worker(xy, yaw=0.0) -> HumanState:
    xy = np.asarray(xy, dtype=np.float64)
    kp = world_keypoints(xy, yaw, yaw, 1.75, Posture.STAND, 0.0, 0.0, 0.0)
    return HumanState(1, (0.95, 0.85, 0.15), 1.75, xy, yaw, yaw, 0.0, Posture.STAND, 0, False, kp)


@pytest.fixture(scope="module")
def renderer():
    layout = load_layout("default")
    return Renderer(layout, layout.obstacles, RenderConfig(), DEFAULT_CAMERA)


def test_image_size_and_scaled_intrinsics(renderer):
    v = renderer.render(np.array([3.0, 4.0, 0.5]), [], [], Lighting())
    assert v.image.shape == (240, 320, 3) and v.image.dtype == np.uint8
    cam = v.camera
    assert cam.width_px == 320 and cam.fx_px == pytest.approx(DEFAULT_CAMERA.fx_px / 2)
    assert cam.hfov_rad == pytest.approx(DEFAULT_CAMERA.hfov_rad)
    big = render_camera(DEFAULT_CAMERA, RenderConfig(width_px=640, height_px=480))
    assert big == DEFAULT_CAMERA


def test_worker_lands_where_the_pinhole_model_projects_it(renderer):
    pose = np.array([7.2, 3.0, np.pi / 2])
    h = _worker((7.2, 5.5))
    v = renderer.render(pose, [h], [], Lighting(), with_labels=True)
    hi = v.instance_keys.index(("human", 1)) + 1
    uv, _ = project(h.keypoints, pose, v.camera)
    torso = uv[[5, 6, 11, 12]].mean(axis=0).round().astype(int)
    assert v.instances[torso[1], torso[0]] == hi


def test_occluders_hide_a_worker_behind_them(renderer):
    # The rack at (7.2, 7.6) is 3.2 m long, 0.9 m deep and 2.4 m high: a worker behind it is
    # hidden from a camera south of it, a worker in front of it is not.
    pose = np.array([7.2, 3.0, np.pi / 2])
    behind = renderer.render(pose, [_worker((7.2, 9.5))], [], Lighting(), with_labels=True)
    front = renderer.render(pose, [_worker((7.2, 6.0))], [], Lighting(), with_labels=True)
    hi_front = front.instance_keys.index(("human", 1)) + 1
    assert ("human", 1) not in behind.instance_keys or not np.any(
        behind.instances == behind.instance_keys.index(("human", 1)) + 1)
    assert np.sum(front.instances == hi_front) > 200


def test_same_seed_same_images():
    def images(seed):
        w = World(2, 2, render=RenderConfig())
        w.reset(seed=seed)
        return [w.step().images for _ in range(3)]

    a, b, c = images(4), images(4), images(5)
    for fa, fb in zip(a, b, strict=True):
        for ia, ib in zip(fa, fb, strict=True):
            np.testing.assert_array_equal(ia, ib)
    assert not np.array_equal(a[0][0], c[0][0])


def test_rendering_leaves_the_geometric_detections_untouched():
    plain, rendered = World(2, 3), World(2, 3, render=RenderConfig())
    plain.reset(seed=8)
    rendered.reset(seed=8)
    for _ in range(5):
        p, r = plain.step(), rendered.step()
        assert p.images is None and r.images is not None
        for a, b in zip(p.observations, r.observations, strict=True):
            np.testing.assert_array_equal(a.boxes_px, b.boxes_px)


def test_lighting_is_drawn_per_episode():
    a = Lighting.draw(np.random.default_rng(1))
    b = Lighting.draw(np.random.default_rng(2))
    assert a != b and 0.2 <= a.exposure <= 3.0
    with pytest.raises(ValueError):
        RenderConfig(width_px=4)


def test_degradation_units_and_seeding():
    flat = np.full((120, 160, 3), 128, np.uint8)
    cfg = DegradeConfig(noise_std_8bit=10.0)
    a = degrade(flat, cfg, np.random.default_rng(0))
    b = degrade(flat, cfg, np.random.default_rng(0))
    np.testing.assert_array_equal(a, b)
    assert float(a.astype(np.float64).std()) == pytest.approx(10.0, rel=0.05)
    edge = np.zeros((40, 40, 3), np.uint8)
    edge[:, 20:] = 255
    blurred = degrade(edge, DegradeConfig(blur_kernel_px=5), np.random.default_rng(0))
    assert 0 < blurred[20, 19, 0] < 255
    for extra in (DegradeConfig(motion_blur_px=7), DegradeConfig(jpeg_quality=30)):
        assert degrade(edge, extra, np.random.default_rng(0)).shape == edge.shape
    assert np.array_equal(degrade(flat, DegradeConfig(), np.random.default_rng(0)), flat)


@pytest.mark.parametrize("bad", [dict(blur_kernel_px=4), dict(blur_kernel_px=1),
                                 dict(noise_std_8bit=-1.0), dict(jpeg_quality=101)])
def test_degradation_is_validated(bad):
    with pytest.raises(ValueError):
        DegradeConfig(**bad)
