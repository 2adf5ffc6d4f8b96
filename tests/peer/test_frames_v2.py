"""Wire schema 2 between the sim and the peer: keypoints by detection row, truth views, and
what the peer makes of a detector that sends no track ids. No network."""

from __future__ import annotations

import numpy as np
import pytest

from codec import FrameMsg, decode_frame, decode_truth, encode
from peer.frames import observation_from_msg
from sim_bridge.bridge import FrameSource, frame_msg, keypoints_by_row, truth_msg, truth_views

from .fakes import CAM


@pytest.fixture(scope="module")
def frames():
    from sim_bridge.world import World

    out = {}
    for ids in ("anonymous", "oracle"):
        w = World(scenario=3, num_robots=4, num_humans=3, ids=ids)
        out[ids] = [w.reset(seed=6)] + [w.step() for _ in range(40)]
    return out


@pytest.mark.parametrize("ids", ["anonymous", "oracle"])
def test_frames_round_trip_with_keypoints_by_row(frames, ids):
    people = 0
    for wf in frames[ids]:
        for obs in wf.observations:
            msg = frame_msg(obs)
            for d in msg.kp:
                assert msg.cls[d] == 0
                np.testing.assert_array_equal(msg.kp[d], obs.keypoints[int(obs.tracks[d])])
            back = observation_from_msg(decode_frame(encode(msg)))
            np.testing.assert_array_equal(back.tracks, obs.tracks)
            assert sorted(back.keypoints) == sorted(obs.keypoints)
            for h in obs.keypoints:
                np.testing.assert_allclose(back.keypoints[h], obs.keypoints[h], rtol=1e-6)
            people += int((obs.classes == 0).sum())
    assert people > 50


def test_truth_views_name_the_worker_of_each_person_row(frames):
    for wf in frames["anonymous"][:20]:
        views = truth_views([o.robot for o in wf.observations], wf.det_truth)
        msg = decode_truth(encode(truth_msg(wf.frame, wf.humans, views=views)))
        assert [v.robot for v in msg.views] == ["r1", "r2", "r3", "r4"]
        for v, o, truth in zip(msg.views, wf.observations, wf.det_truth, strict=True):
            assert v.det.tolist() == np.flatnonzero(o.classes == 0).tolist()
            assert v.human.tolist() == truth[o.classes == 0].tolist()
            assert set(v.human.tolist()) <= {h.id for h in wf.humans}


def test_the_bridge_source_keeps_det_truth(frames):
    from sim_bridge.world import World

    src = FrameSource(World(scenario=3, num_robots=2, num_humans=2), seed=6, lookahead=3)
    wf, _ = src.next()
    assert len(wf.det_truth) == 2 and wf.true_poses.shape == (2, 3)


def _frame(track: list[int], kp_rows: list[int]) -> FrameMsg:
    m = len(track)
    cls = [0 if t != -9 else 4 for t in track]
    return FrameMsg(robot="r1", frame=1, ts=1.0, t=0.1, pose=np.zeros(3), cam=CAM, cls=cls,
                    box=np.tile([10, 10, 50, 90], (m, 1)), conf=np.full(m, 0.9),
                    track=[-1 if t == -9 else t for t in track], color=np.full((m, 3), 0.5),
                    kp={d: np.full((17, 3), d / 10) for d in kp_rows}, vis=0.5)


def test_a_detector_without_track_ids_gets_frame_local_ids_in_row_order():
    # Rows: person, desk, person, person; every person sends track -1.
    obs = observation_from_msg(_frame([-1, -9, -1, -1], [0, 3]))
    assert obs.tracks.tolist() == [0, -1, 1, 2]
    assert sorted(obs.keypoints) == [0, 2]
    np.testing.assert_array_equal(obs.keypoints[2], np.full((17, 3), 0.3, np.float32))
    assert obs.humans() == [0, 1, 2]


def test_repeated_track_ids_are_replaced_too():
    obs = observation_from_msg(_frame([5, 5, -9], [1]))
    assert obs.tracks.tolist() == [0, 1, -1] and list(obs.keypoints) == [1]


def test_distinct_track_ids_key_the_keypoints():
    obs = observation_from_msg(_frame([-9, 42, 7], [1, 2]))
    assert obs.tracks.tolist() == [-1, 42, 7] and sorted(obs.keypoints) == [7, 42]
    np.testing.assert_array_equal(obs.keypoints[42], np.full((17, 3), 0.1, np.float32))


def test_keypoints_by_row_maps_a_track_to_its_row(frames):
    obs = frames["oracle"][10].observations[0]
    rows = keypoints_by_row(obs)
    assert all(int(obs.tracks[d]) in obs.keypoints for d in rows)
    assert len(rows) == len(obs.keypoints)
