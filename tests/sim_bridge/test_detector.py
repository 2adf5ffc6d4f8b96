import numpy as np

from sim_bridge import scalar
from sim_bridge.detector import (
    _BODY_POINTS,
    DetectorConfig,
    _boxes_from_corners,
    project,
    visibility_ratio,
)
from sim_bridge.world import World
from swarm.classes import NUM_KEYPOINTS, ObjectClass
from swarm.observation import CameraModel
from tests.sim_bridge.worlds import stepped_world


def _box_from_uv(uv: np.ndarray, cam: CameraModel) -> np.ndarray | None:
    """The box of one thing's projected points in front of the camera (None: none, or under
    2 px), one thing at a time: the definition the detector's vectorised boxes are held to."""
    if len(uv) == 0:
        return None
    x1, y1 = np.nanmin(uv, axis=0).tolist()
    x2, y2 = np.nanmax(uv, axis=0).tolist()
    x1, x2 = scalar.clip(x1, 0, cam.width_px - 1), scalar.clip(x2, 0, cam.width_px - 1)
    y1, y2 = scalar.clip(y1, 0, cam.height_px - 1), scalar.clip(y2, 0, cam.height_px - 1)
    if x2 - x1 < 2 or y2 - y1 < 2:
        return None
    return np.array([x1, y1, x2, y2], dtype=np.float64)


def _observations(quality: float = 1.0, frames: int = 200):
    w = World(2, detector=DetectorConfig(quality=quality))
    w.reset(seed=0)
    return [o for _ in range(frames) for o in w.step().observations]


def test_observations_are_well_formed():
    for o in _observations(frames=50):
        assert 0.0 <= o.visibility <= 1.0
        w, h = o.camera.width_px, o.camera.height_px
        assert np.all(o.boxes_px[:, 0] <= o.boxes_px[:, 2])
        assert np.all(o.boxes_px >= 0)
        assert np.all(o.boxes_px[:, [0, 2]] < w)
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


def test_boxes_of_many_objects_equal_the_boxes_one_by_one():
    # The detector boxes every object of a frame in one vectorised call; it must give exactly
    # the per-object box (same pixels, same objects left out), or data sets change.
    w = World(3)
    w.reset(seed=3)
    corners = w.detector.obj_corners
    rng = np.random.default_rng(0)
    cam = w.robots[0].camera
    checked = 0
    for _ in range(40):
        pose = np.array([*rng.uniform([0, 0], w.layout.floor_m), rng.uniform(-np.pi, np.pi)])
        boxes, ok = _boxes_from_corners(corners, pose, cam)
        for k in range(len(corners)):
            uv, d = project(corners[k], pose, cam)
            one = _box_from_uv(uv[d > 0.3], cam)
            assert ok[k] == (one is not None)
            if one is not None:
                np.testing.assert_array_equal(boxes[k], one)
                checked += 1
    assert checked > 100


def test_all_cameras_at_once_detect_what_each_camera_alone_does():
    # detect_frame works out the geometry of every camera of a frame in one go; each
    # camera's observation must be exactly the one it gets alone (same draws, same bytes).
    import copy

    w, wf = stepped_world(seed=5, steps=8)
    cams = [(r.id, r.pose, r.camera, copy.deepcopy(w.det_rngs[i]), 2000 + i)
            for i, r in enumerate(w.robots)]
    occ = w.static_occluders  # any occluder set: both calls see the same one
    together = w.detector.detect_frame(copy.deepcopy(cams), wf.frame, wf.t_s,
                                       w._last_states, occ)
    people = 0
    for cam, obs in zip(cams, together, strict=True):
        alone = w.detector.detect(cam[0], wf.frame, wf.t_s, cam[1], cam[2], w._last_states,
                                  occ, copy.deepcopy(cam[3]), cam[4])
        for name in ("classes", "boxes_px", "confs", "tracks", "colors", "pose"):
            np.testing.assert_array_equal(getattr(obs, name), getattr(alone, name))
        assert obs.keypoints.keys() == alone.keypoints.keys()
        for k in obs.keypoints:
            np.testing.assert_array_equal(obs.keypoints[k], alone.keypoints[k])
        assert obs.visibility == alone.visibility
        people += len(obs.keypoints)
    assert people > 0


def test_worker_boxes_of_all_cameras_equal_the_boxes_one_by_one():
    w, _ = stepped_world(seed=2, steps=5)
    states = w._last_states
    det = w.detector
    poses = np.array([r.pose for r in w.robots])
    cam = w.robots[0].camera
    pts = det.scene_points(states)[det.obj_owners.size:]
    uv, depth = project(pts, poses, cam)
    seen = np.ones(depth.shape, dtype=bool)
    may, boxes, _ = det._human_odds(poses, cam, states, uv, depth, seen)
    checked = 0
    for r in range(len(poses)):
        for k in range(len(states)):
            part = slice(_BODY_POINTS * k, _BODY_POINTS * (k + 1))
            one = _box_from_uv(uv[r, part][depth[r, part] > 0.3], cam)
            assert may[r, k] == (one is not None)
            if one is not None:
                np.testing.assert_array_equal(boxes[r, k], one)
                checked += 1
    assert checked > 5
