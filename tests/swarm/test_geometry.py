import numpy as np
import pytest

from swarm.geometry import floor_from_boxes, robot_to_world
from swarm.observation import CameraModel
from tests.swarm.synth import CAMERA, project

CAM = CAMERA


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (3.0, -2.0, 0.7), (10.0, 5.0, -2.5)])
def test_bottom_centre_back_projects_to_the_floor_point(pose):
    pose = np.array(pose)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    for fwd, left in [(2.0, 0.0), (5.0, 1.5), (8.0, -2.0)]:
        xy = pose[:2] + np.array([c * fwd - s * left, s * fwd + c * left])
        box = project(xy, pose, CAM, 0.5, 1.7)
        fp = floor_from_boxes(box[None], np.array([0]), CAM, pose)
        assert fp.world_xy[0] == pytest.approx(xy, abs=1e-3)
        assert fp.range_m[0] == pytest.approx(np.hypot(fwd, left), abs=1e-3)
        assert fp.bearing_rad[0] == pytest.approx(np.arctan2(left, fwd), abs=1e-4)


def test_above_horizon_falls_back_to_box_height():
    # A person 1.75 m tall at 5 m is 140 px tall; bottom clipped above the principal row.
    box = np.array([[300.0, 100.0, 340.0, 240.0]])
    fp = floor_from_boxes(box, np.array([0]), CAM, np.zeros(3))
    assert fp.forward_m[0] == pytest.approx(400.0 * 1.75 / 140.0)


def test_range_is_clamped_to_camera_range():
    cam = CameraModel(400.0, 400.0, 320.0, 240.0, 640, 480, 1.0, 6.0)
    box = np.array([[300.0, 230.0, 340.0, 241.0]])  # 1 px below the horizon: 400 m away
    fp = floor_from_boxes(box, np.array([1]), cam, np.zeros(3))
    assert fp.range_m[0] == pytest.approx(6.0)


def test_robot_to_world_rotation():
    x, y = robot_to_world(np.array([1.0]), np.array([0.0]), np.array([1.0, 2.0, np.pi / 2]))
    assert (x[0], y[0]) == pytest.approx((1.0, 3.0))
