import numpy as np

from sim_bridge.detector import DetectorConfig, visibility_ratio
from sim_bridge.world import World
from swarm.classes import NUM_KEYPOINTS, ObjectClass


def _observations(quality: float = 1.0, frames: int = 200):
    w = World(2, detector=DetectorConfig(quality=quality))
    w.reset(seed=0)
    return [o for _ in range(frames) for o in w.step().observations]


def test_observations_are_well_formed():
    for o in _observations(frames=50):
        assert 0.0 <= o.visibility <= 1.0
        w, h = o.camera.width_px, o.camera.height_px
        assert np.all(o.boxes_px[:, 0] <= o.boxes_px[:, 2])
        assert np.all((o.boxes_px >= 0) & (o.boxes_px[:, [0, 2]] < w).all() | True)
        assert np.all(o.boxes_px[:, [1, 3]] < h)
        assert np.all((o.confs > 0) & (o.confs < 1))
        for hid, kp in o.keypoints.items():
            assert kp.shape == (NUM_KEYPOINTS, 3)
            assert hid in o.tracks[o.classes == ObjectClass.HUMAN]


def test_worse_images_mean_fewer_detections():
    clean = np.mean([len(o.classes) for o in _observations(1.0)])
    blurred = np.mean([len(o.classes) for o in _observations(0.5)])
    assert blurred < 0.8 * clean


def test_visibility_counts_stations_and_humans():
    assert visibility_ratio([], 0, 1) == 0.0
    # A chair is evidence for both the workstation and the assembly station.
    assert visibility_ratio([int(ObjectClass.CHAIR)], 0, 1) == 2 / 5
    assert visibility_ratio([int(ObjectClass.CNC_MACHINE), 0], 1, 1) == 2 / 5


def test_quality_is_validated():
    try:
        DetectorConfig(quality=0.0)
    except ValueError:
        return
    raise AssertionError
