"""The per-robot tracker, the fleet id rules and the identity pipeline on hand-built input."""

from __future__ import annotations

import numpy as np
import pytest

from swarm.tracking import FleetConfig, FleetIds, PersonTracker, RobotIdentity, TrackerConfig
from swarm.tracking.fleet import MAX_FLEET_ID, TrackReport, mint_id
from swarm.tracking.measure import PersonMeasurement, measure_persons, ray_covariance
from swarm.tracking.tracker import FORBIDDEN, Track, assign
from tests.swarm.tracking.scenes import BLUE, RED, Robot, Worker, line, observe


def meas(x: float, y: float, app=RED, row: int = 0) -> PersonMeasurement:
    return PersonMeasurement(row=row, local=row, xy=np.array([x, y]),
                             cov=ray_covariance(4.0, 0.0), app=np.asarray(app, float),
                             range_m=4.0, conf=0.9)


def test_a_steady_walk_is_one_track_and_its_velocity_is_learnt():
    tr = PersonTracker()
    ids = set()
    for k in range(40):
        (t,) = tr.update(k, [meas(1.0 + 0.12 * k, 2.0)])  # 1.2 m/s along x
        ids.add(t.id)
    assert ids == {1}
    np.testing.assert_allclose(t.vel, [1.2, 0.0], atol=0.1)


@pytest.mark.parametrize(("gap_frames", "same"), [(15, True), (25, False)])
def test_a_gap_under_two_seconds_keeps_the_track_a_longer_one_ends_it(gap_frames, same):
    tr = PersonTracker(TrackerConfig(max_gap_s=2.0))
    for k in range(20):
        (first,) = tr.update(k, [meas(3.0, 3.0)])
    for k in range(20, 20 + gap_frames):
        assert tr.update(k, []) == []
    (again,) = tr.update(20 + gap_frames, [meas(3.0, 3.0)])
    assert (again.id == first.id) is same


def test_a_track_knows_how_long_it_coasted_before_its_latest_detection():
    tr = PersonTracker()
    (t,) = tr.update(0, [meas(3.0, 3.0)])
    assert t.gap_frames == 0  # born
    (t,) = tr.update(1, [meas(3.0, 3.0)])
    assert t.gap_frames == 1
    for k in range(2, 6):
        tr.update(k, [])
    (t,) = tr.update(6, [meas(3.0, 3.0)])
    assert t.gap_frames == 5


def test_a_worker_seen_every_few_frames_keeps_one_track_and_a_positive_covariance():
    # A peer that skips late frames, or a camera that drops some: 1 to 6 frames between
    # detections, the viewing ray turning as the worker walks a circle round the robot's
    # side. The short covariance update P - KHP lost its symmetry here and crashed the gate.
    rng = np.random.default_rng(3)
    tr = PersonTracker()
    ids, frame = set(), 0
    for _ in range(400):
        frame += int(rng.integers(1, 7))
        t_s = frame * 0.1
        xy = np.array([6 + 3 * np.cos(0.3 * t_s), 3 * np.sin(0.3 * t_s)])
        rng_m, ray = float(np.hypot(*xy)), float(np.arctan2(xy[1], xy[0]))
        cov = ray_covariance(rng_m, ray)
        z = rng.multivariate_normal(xy, cov)
        (t,) = tr.update(frame, [PersonMeasurement(0, 0, z, cov, np.asarray(RED, float),
                                                   rng_m, 0.9)])
        ids.add(t.id)
        np.testing.assert_array_equal(t.P, t.P.T)
        assert np.linalg.eigvalsh(t.P).min() > 0
    assert ids == {1}
    assert np.hypot(*(t.xy - xy)) < 1.0


def test_a_correction_is_the_kalman_update():
    # The plain-float update against the textbook matrices on a hand-built state:
    # K = P H^T S^-1, s' = s + K (z - Hs), and P' both as (I - KH) P and in Joseph's form
    # (I - KH) P (I - KH)^T + K R K^T (equal for this K), exactly symmetric.
    tr = PersonTracker()
    A = np.array([[1.0, 0.2, 0.1, 0.0], [0.3, 0.8, 0.0, 0.2], [0.0, 0.1, 0.5, 0.1],
                  [0.2, 0.0, 0.1, 0.6]])
    P = A @ A.T + 0.05 * np.eye(4)
    s = np.array([1.0, 2.0, 0.5, -0.3])
    m = meas(1.4, 1.7)
    t = Track(1, s.copy(), P.copy(), np.array([0.5, 0.5, 0.5]), born=0, last=0)
    tr.correct(1, t, m)
    H = np.hstack([np.eye(2), np.zeros((2, 2))])
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + m.cov)
    IKH = np.eye(4) - K @ H
    np.testing.assert_allclose(t.s, s + K @ (m.xy - H @ s), rtol=1e-12)
    np.testing.assert_allclose(t.P, IKH @ P, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(t.P, IKH @ P @ IKH.T + K @ m.cov @ K.T, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(t.P, t.P.T)
    alpha = tr.cfg.app_alpha
    np.testing.assert_allclose(t.app, (1 - alpha) * 0.5 + alpha * np.asarray(RED))


def test_predicting_k_frames_at_once_is_k_single_steps_and_known_states_are_taken():
    tr = PersonTracker()
    tr.update(0, [meas(1.0, 1.0)])
    tr.update(1, [meas(1.1, 1.0)])
    (t,) = tr.tracks
    s, P = tr.ahead(t.s, t.P, 3)
    s1, P1 = t.s, t.P
    for _ in range(3):
        s1, P1 = tr.ahead(s1, P1, 1)
    np.testing.assert_allclose(s, s1)
    np.testing.assert_allclose(P, P1)
    # States already predicted to the frame (the replica's own) are taken, not recomputed.
    given = (np.array([9.0, 9.0, 0.0, 0.0]), np.eye(4))
    tr.predict(2, known={t.id: given})
    assert tr.tracks[0].s is given[0]


def test_cost_matrix_scores_given_tracks_as_its_own_and_assign_picks_the_cheapest():
    tr = PersonTracker()
    tr.update(0, [meas(1.0, 1.0, row=0), meas(5.0, 1.0, BLUE, row=1)])
    ms = [meas(5.1, 1.0, BLUE, row=0), meas(1.1, 1.0, row=1)]
    own = tr.cost_matrix(ms)
    np.testing.assert_array_equal(tr.cost_matrix(ms, list(tr.tracks)), own)
    np.testing.assert_array_equal(tr.cost_matrix(ms, tr.tracks[1:]), own[1:])
    assert tr.cost_matrix(ms, []).shape == (0, 2)
    assert sorted(assign(own)) == [(0, 1), (1, 0)]
    # One row or one column: the cheapest pair, none when every pair is outside the gates.
    assert assign(own[1:]) == [(0, 0)]
    assert assign(own[:, 1:]) == [(0, 0)]
    assert assign(np.full((1, 3), FORBIDDEN)) == []


def test_two_workers_apart_are_two_tracks_and_appearance_keeps_them_apart():
    tr = PersonTracker()
    for k in range(10):
        a, b = tr.update(k, [meas(2.0, 2.0, RED, 0), meas(2.3, 2.1, BLUE, 1)])
    assert a.id != b.id
    # the same two, listed the other way round: each detection keeps its worker's track
    b2, a2 = tr.update(10, [meas(2.3, 2.1, BLUE, 0), meas(2.0, 2.0, RED, 1)])
    assert (a2.id, b2.id) == (a.id, b.id)


def test_ray_covariance_is_long_along_the_ray_and_narrow_across():
    c = ray_covariance(10.0, np.pi / 2)  # looking along +y
    assert c[1, 1] > 10 * c[0, 0]
    np.testing.assert_allclose(c, c.T)
    np.testing.assert_allclose(np.linalg.eigvalsh(c), sorted([0.11 ** 2, 0.47 ** 2]), rtol=1e-6)


def test_minted_ids_fit_a_key_chunk_and_differ():
    ids = {mint_id("r1", f, t) for f in range(50) for t in range(1, 5)}
    assert len(ids) == 200 and all(0 <= h <= MAX_FLEET_ID for h in ids)


def _track(tid: int, x: float, y: float, app=RED) -> Track:
    return Track(tid, np.array([x, y, 0.0, 0.0]), np.diag([0.04, 0.04, 0.25, 0.25]),
                 np.asarray(app, float), born=0, last=0)


def _report(robot: str, frame: int, human: int, x: float, y: float, born: int = 0,
            since: int = 0, app=RED) -> TrackReport:
    return TrackReport(robot, frame, human, born, np.array([x, y]), np.zeros(2), 0.2,
                       np.asarray(app, float), since)


def test_a_report_is_used_from_the_next_frame_on_only():
    f = FleetIds("r1")
    f.receive([_report("r2", 5, 777, 3.0, 3.0)])
    t = _track(1, 3.0, 3.0)
    ids, _, _ = f.assign(5, [t], [t])  # same frame as the report: not known yet, mint
    assert ids[0] != 777
    f2 = FleetIds("r1")
    f2.receive([_report("r2", 5, 777, 3.0, 3.0)])
    ids2, _, reports = f2.assign(6, [t], [t])
    assert ids2 == [777] and reports[0].human == 777 and reports[0].born == 0


def test_a_new_track_adopts_the_id_that_predicts_it_and_not_a_far_one():
    f = FleetIds("r1")
    f.receive([_report("r2", 9, 111, 3.0, 3.0), _report("r2", 9, 222, 8.0, 3.0, app=BLUE)])
    t = _track(1, 7.9, 3.1, BLUE)
    ids, _, _ = f.assign(10, [t], [t])
    assert ids == [222]


def test_merge_moves_to_the_older_id_after_merge_frames():
    cfg = FleetConfig(merge_frames=3)
    f = FleetIds("r1", cfg)
    t = _track(1, 3.0, 3.0)
    (mine,), _, _ = f.assign(0, [t], [t])  # minted at frame 0
    older = 5  # born at -10: older than ours
    seen = []
    for k in range(1, 6):
        f.receive([_report("r2", k - 1, older, 3.05, 3.0, born=-10)])
        ids, renames, _ = f.assign(k, [t], [t])
        seen.append((ids[0], renames))
    assert [s[0] for s in seen] == [mine, mine, older, older, older]
    assert seen[2][1] == {mine: older}


@pytest.mark.parametrize(("late_frames", "told", "merges"),
                         [(4, True, True), (4, False, False), (12, True, False)])
def test_merge_waits_for_reports_that_come_late_when_told_how_late(late_frames, told, merges):
    # r2's messages reach us late_frames after their frame (a loaded host): its reports are
    # older than merge_age_frames, but they are the newest r2 has sent. Told the frame of
    # its newest message, r1 counts them fresh, up to max_report_lag_s (1 s, 10 frames).
    f = FleetIds("r1", FleetConfig(merge_frames=3, merge_age_frames=2))
    t = _track(1, 3.0, 3.0)
    (mine,), _, _ = f.assign(0, [t], [t])
    older = 5
    got = []
    for k in range(1, 25):
        sent = k - 1 - late_frames
        if sent >= 0:
            f.receive([_report("r2", sent, older, 3.05, 3.0, born=-10)],
                      {"r2": sent} if told else None)
        ids, _, _ = f.assign(k, [t], [t])
        got.append(ids[0])
    assert (got[-1] == older) is merges
    assert got[0] == mine


def test_a_robot_heard_reporting_nobody_is_not_late():
    # r2 reported our worker at frame 0, then (frames 1..) reports nobody: it is heard on
    # time, so its old report ages out as before and is not taken for a late one.
    f = FleetIds("r1", FleetConfig(merge_age_frames=2))
    f.receive([_report("r2", 0, 777, 3.0, 3.0)], {"r2": 0})
    for k in range(1, 6):
        f.receive([], {"r2": k})
        f._apply_pending(k + 1)
        assert f._window_start("r2", k + 1) == k + 1 - 2
    f.receive([], {"r2": 3})  # an older message arriving after the newer ones: no effect
    f._apply_pending(7)
    assert f._heard["r2"] == 5


def test_the_younger_claim_lets_an_id_go_when_another_robot_reports_it_elsewhere():
    f = FleetIds("r1", FleetConfig(conflict_frames=2))
    f.receive([_report("r2", 0, 999, 9.0, 9.0, since=0)])
    t = _track(1, 3.0, 3.0)
    f.held[1], f.since[1] = 999, 5  # we took 999 at frame 5; r2 has had it since frame 0
    ids = []
    for k in range(6, 9):
        f.receive([_report("r2", k - 1, 999, 9.0, 9.0, since=0)])
        got, _, _ = f.assign(k, [t], [t])
        ids.append(got[0])
    assert ids[0] == 999 and ids[1] != 999 and ids[2] == ids[1]


@pytest.mark.parametrize(("gap_frames", "keeps"), [(1, True), (2, True), (3, False), (10, False)])
def test_a_track_found_again_after_coasting_has_the_shorter_claim(gap_frames, keeps):
    # We have carried 999 since frame 0, r2 since frame 5, and r2 reports it elsewhere. Our
    # track was just found again after gap_frames - 1 frames unseen: from 0.3 s of coasting
    # on, its claim restarts now and it is we who let 999 go.
    f = FleetIds("r1", FleetConfig(conflict_frames=2, claim_gap_s=0.3))
    t = _track(1, 3.0, 3.0)
    t.gap_frames = gap_frames
    f.held[1], f.since[1] = 999, 0
    ids, claims = [], []
    for k in range(6, 9):
        f.receive([_report("r2", k - 1, 999, 9.0, 9.0, since=5)])
        got, _, reports = f.assign(k, [t], [t])
        ids.append(got[0])
        claims.append(reports[0].since)
        t.gap_frames = 1  # seen in every frame from then on
    if keeps:
        assert ids == [999, 999, 999] and claims == [0, 0, 0]
    else:
        assert ids[0] == 999 and claims[0] == 6  # the claim restarted at the regained frame
        assert ids[1] != 999 and ids[2] == ids[1]


def test_fleet_config_refuses_a_claim_gap_that_is_not_positive():
    with pytest.raises(ValueError, match="claim_gap_s"):
        FleetConfig(claim_gap_s=0.0)


def test_identity_keys_the_frame_by_fleet_ids():
    robot = Robot("r1", (0.0, 6.0, 0.0))
    w1, w2 = Worker(1, line((4, 5), (4, 5), 1), RED), Worker(2, line((6, 7), (6, 7), 1), BLUE)
    obs, truth = observe(robot, [w1, w2], 0, np.random.default_rng(0))
    kp = {i: np.full((17, 3), float(i), np.float32) for i in range(2)}
    obs.keypoints = kp
    idf = RobotIdentity("r1").process(obs)
    assert len(idf.rows) == 2 and set(idf.obs.humans()) == set(idf.rows)
    for h, row in idf.rows.items():
        assert idf.obs.tracks[row] == h
        np.testing.assert_array_equal(idf.obs.keypoints[h], kp[int(obs.tracks[row])])
    assert [r.human for r in idf.reports] == sorted(idf.rows)
    assert len(measure_persons(obs)) == 2 and sorted(truth) == [1, 2]


def test_reports_waiting_for_an_own_frame_are_bounded():
    from swarm.tracking.fleet import MAX_PENDING

    f = FleetIds("r1")
    for k in range(MAX_PENDING + 500):
        f.receive([_report("r2", k, 777, 3.0, 3.0)])
    assert len(f._pending) == MAX_PENDING
    assert f._pending[-1].frame == MAX_PENDING + 499  # the newest kept


def test_merge_follows_another_robot_to_an_id_we_once_moved_away_from():
    # We once merged id 555 into 444 (555 is an alias here), and 444 is gone since. Another
    # robot never made that merge and still calls the worker 555; our new track minted its
    # own id. 555 is the older: we move to it (before, the alias hid it for good and the two
    # robots kept two names for one worker).
    from swarm.tracking.fleet import _Entry

    f = FleetIds("r1", FleetConfig(merge_frames=3))
    t = _track(1, 3.0, 3.0)
    (mine,), _, _ = f.assign(0, [t], [t])
    f.entries[555] = _Entry(-10, {}, alias=444)
    ids = []
    for k in range(1, 6):
        f.receive([_report("r2", k - 1, 555, 3.05, 3.0, born=-10)])
        got, _, _ = f.assign(k, [t], [t])
        ids.append(got[0])
    assert ids == [mine, mine, 555, 555, 555]



def test_a_new_track_beside_one_we_see_in_the_same_frame_adopts_rather_than_mints():
    # r2 reports two same-dressed workers half a metre apart, 100 and 200; we see both in
    # this frame, our track of the first already named 100. The new track fits 200; 100
    # would fit it nearly as well, but our other track is matched to another detection right
    # now, so 100 is not this worker: adopt 200 (before, it minted a third name).
    f = FleetIds("r1")
    a, b = _track(1, 3.0, 3.0), _track(2, 3.5, 3.0)
    f.held[1], f.since[1] = 100, 0
    f.receive([_report("r2", 9, 100, 3.0, 3.0, born=0), _report("r2", 9, 200, 3.5, 3.0, born=1)])
    ids, _, _ = f.assign(10, [a, b], [a, b])
    assert ids == [100, 200]
