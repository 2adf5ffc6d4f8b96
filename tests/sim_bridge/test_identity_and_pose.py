"""Anonymous ids leak nothing, det_truth is the truth, pose noise drifts as documented, the
pose noise leaves every other stream alone, and a same-clothes world dresses everyone alike."""

from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.identity import anonymize
from sim_bridge.pose_noise import PoseNoise
from sim_bridge.world import SAME_CLOTHING, World
from swarm.observation import CameraModel, FrameObservation

CAM = CameraModel(268.5, 268.5, 320.0, 240.0, 640, 480, 1.4, 16.0)


def _obs(people: list[tuple[int, list[float]]]) -> FrameObservation:
    """Two objects, then the people (worker id, box) in the order given, keypoints by id.
    What the camera sees of a person (confidence, colour, keypoints) follows from their box."""
    boxes = [[5, 300, 90, 400], [400, 250, 500, 330]] + [b for _, b in people]
    tracks = [-1, -1] + [h for h, _ in people]
    return FrameObservation(
        robot="r1", frame=7, t_s=0.7, pose=np.array([1.0, 2.0, 0.5]), camera=CAM,
        classes=np.array([4, 9] + [0] * len(people), np.int64),
        boxes_px=np.array(boxes, np.float32),
        confs=np.array([0.6 + b[3] / 1000 for b in boxes], np.float32),
        tracks=np.array(tracks, np.int64),
        colors=np.array([[b[0] / 640, b[1] / 480, 0.5] for b in boxes], np.float32),
        keypoints={h: np.full((17, 3), (b[0] + b[1]) / 1000, np.float32) for h, b in people},
        visibility=0.5)


def _same(a: FrameObservation, b: FrameObservation) -> None:
    for name in ("classes", "boxes_px", "confs", "tracks", "colors"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.keypoints.keys() == b.keypoints.keys()
    for k in a.keypoints:
        np.testing.assert_array_equal(a.keypoints[k], b.keypoints[k])


def test_anonymize_leaks_no_worker_id_nor_the_detector_order():
    # The same scene twice; the workers' ids permuted and the detector lists people by id.
    boxes = {"A": [300, 100, 340, 300], "B": [100, 120, 130, 280], "C": [0, 90, 60, 350],
             "D": [0, 95, 58, 340]}  # C and D both clipped at the left edge
    first = {"A": 1, "B": 2, "C": 3, "D": 4}
    second = {"A": 4, "B": 3, "C": 1, "D": 2}
    one = _obs(sorted(((first[p], b) for p, b in boxes.items())))
    two = _obs(sorted(((second[p], b) for p, b in boxes.items())))
    a1, t1 = anonymize(one)
    a2, t2 = anonymize(two)
    _same(a1, a2)
    assert a1.tracks.tolist() == [-1, -1, 0, 1, 2, 3]
    # Left to right, ties on x1 broken by y1: C (0, 90), D (0, 95), B, A.
    assert t1.tolist() == [-1, -1, 3, 4, 2, 1] and t2.tolist() == [-1, -1, 1, 2, 3, 4]
    assert sorted(a1.keypoints) == [0, 1, 2, 3]
    # Each local id's keypoints are its own person's.
    for local, true in zip(range(4), t1[2:], strict=True):
        np.testing.assert_array_equal(a1.keypoints[local], one.keypoints[int(true)])


def test_anonymize_keeps_objects_and_a_frame_without_people():
    o = _obs([])
    a, t = anonymize(o)
    _same(a, o)
    assert t.tolist() == [-1, -1] and a.keypoints == {}


@pytest.fixture(scope="module")
def runs():
    """The same seed as oracle and anonymous, both with the default pose noise."""
    out = {}
    for ids in ("oracle", "anonymous"):
        w = World(3, 4, 3, ids=ids)
        frames = [w.reset(seed=4)] + [w.step() for _ in range(120)]
        out[ids] = frames
    return out


def test_det_truth_names_the_true_worker_of_every_row(runs):
    checked = 0
    for fo, fa in zip(runs["oracle"], runs["anonymous"], strict=True):
        for r, (oo, oa) in enumerate(zip(fo.observations, fa.observations, strict=True)):
            persons = oo.classes == 0
            np.testing.assert_array_equal(fo.det_truth[r], np.where(persons, oo.tracks, -1))
            # The same detections, person rows reordered: match them by box.
            by_box = {tuple(b): int(h)
                      for b, h in zip(oo.boxes_px.tolist(), oo.tracks, strict=True)}
            for b, h, cls in zip(oa.boxes_px.tolist(), fa.det_truth[r], oa.classes, strict=True):
                assert by_box[tuple(b)] == (h if cls == 0 else -1)
                checked += int(cls == 0)
            assert sorted(oa.tracks[oa.classes == 0].tolist()) == list(range(int(persons.sum())))
            assert (oa.tracks[oa.classes != 0] == -1).all()
            for local, row in zip(oa.tracks, range(len(oa.classes)), strict=True):
                if local >= 0:
                    np.testing.assert_array_equal(oa.keypoints[int(local)],
                                                  oo.keypoints[int(fa.det_truth[r][row])])
            # Person rows of an anonymous frame are sorted by the left edge of the box.
            x1 = oa.boxes_px[oa.classes == 0, 0]
            assert (np.diff(x1) >= 0).all()
    assert checked > 100
    # The world itself (workers, robots, the panning camera) is the same in both modes.
    for fo, fa in zip(runs["oracle"], runs["anonymous"], strict=True):
        np.testing.assert_array_equal(fo.true_poses, fa.true_poses)
        np.testing.assert_array_equal([o.pose for o in fo.observations],
                                      [o.pose for o in fa.observations])


def test_zero_pose_noise_reports_the_exact_pose_and_changes_nothing_else(runs):
    w = World(3, 4, 3, ids="oracle", pose_noise=(0.0, 0.0))
    frames = [w.reset(seed=4)] + [w.step() for _ in range(120)]
    for f0, fn in zip(frames, runs["oracle"], strict=True):
        np.testing.assert_array_equal(f0.true_poses, fn.true_poses)
        for r, (a, b) in enumerate(zip(f0.observations, fn.observations, strict=True)):
            assert np.array_equal(a.pose, f0.true_poses[r])  # bit for bit
            for name in ("classes", "boxes_px", "confs", "tracks", "colors"):
                np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
            assert a.visibility == b.visibility
        assert [h.xy.tolist() for h in f0.humans] == [h.xy.tolist() for h in fn.humans]
    # With noise the reported pose is off, but by little: decimetres and degrees.
    err = np.array([[o.pose - f.true_poses[r] for r, o in enumerate(f.observations)]
                    for f in runs["oracle"]])
    err[..., 2] = (err[..., 2] + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(err[..., :2]).max() > 0.01 and np.abs(err[..., :2]).max() < 0.6
    assert np.abs(err[..., 2]).max() < np.deg2rad(12)


def test_pose_noise_is_seeded():
    def poses(seed):
        w = World(2, 3, 1, pose_noise=(0.2, 3.0))
        frames = [w.reset(seed=seed)] + [w.step() for _ in range(20)]
        return np.array([[o.pose for o in f.observations] for f in frames])

    assert np.array_equal(poses(3), poses(3))
    assert not np.array_equal(poses(3), poses(4))


def test_pose_noise_statistics():
    rng = np.random.default_rng(0)
    noise = PoseNoise(4, 0.10, 2.0, 0.1, rng)
    errs = [noise.error.copy()]
    for _ in range(20000):
        noise.step()
        errs.append(noise.error.copy())
    e = np.array(errs)                                    # (T, robots, 3)
    assert e[:, :, :2].std() == pytest.approx(0.10, rel=0.1)
    assert e[:, :, 2].std() == pytest.approx(np.deg2rad(2.0), rel=0.1)
    assert abs(e.mean(axis=0)).max() < 0.05
    # Drifting, not white: frame-to-frame correlation exp(-0.1 / 10) = 0.990; at 10 s ~ 1/e.
    x = e[:, 0, 0]
    lag = lambda k: float(np.corrcoef(x[:-k], x[k:])[0, 1])  # noqa: E731
    assert lag(1) > 0.98
    assert 0.2 < lag(100) < 0.55
    # Robots drift independently.
    assert abs(np.corrcoef(e[:, 0, 0], e[:, 1, 0])[0, 1]) < 0.2


def test_pose_noise_refuses_negative_values():
    with pytest.raises(ValueError):
        World(1, 2, pose_noise=(-0.1, 2.0))
    with pytest.raises(ValueError):
        World(1, 2, ids="global")


def test_same_clothes_dresses_every_worker_alike():
    w = World(3, 4, 4, same_clothes=True, ids="oracle")
    wf = w.reset(seed=2)
    assert {h.clothing_index for h in wf.humans} == {SAME_CLOTHING}
    assert len({h.color for h in wf.humans}) == 1
    assert len({h.color_name for h in w.humans}) == 1
    colours = []
    for _ in range(60):
        for o in wf.observations:
            colours += o.colors[o.classes == 0].tolist()
        wf = w.step()
    colours = np.array(colours)
    assert len(colours) > 20
    # One colour for all, up to the detector's colour jitter (0.05 per channel).
    assert np.abs(colours - np.array(wf.humans[0].color)).max() < 0.3
    default = World(3, 4, 4).reset(seed=2)
    assert len({h.color for h in default.humans}) == 4


def test_same_clothes_reach_the_renderer():
    from sim_bridge.render import RenderConfig

    same = World(1, 2, 2, render=RenderConfig(), same_clothes=True).reset(seed=1)
    own = World(1, 2, 2, render=RenderConfig()).reset(seed=1)
    assert same.images is not None
    assert not all(np.array_equal(a, b) for a, b in zip(same.images, own.images, strict=True))
