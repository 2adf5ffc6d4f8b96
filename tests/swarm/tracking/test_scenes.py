"""The scenes of issue 16, scripted: crossing, side by side, leaving and coming back,
entering mid-episode, all dressed alike, the minting robot dying; four robots with pose
errors around a 12 x 12 m hall."""

from __future__ import annotations

import numpy as np
import pytest

from swarm.tracking.naming import NAMINGS
from tests.swarm.tracking.scenes import BLUE, GREEN, GREY, RED, Robot, Worker, line, run_scene

# Four robots at the hall's edges looking in, each with its own localisation error.
ROBOTS = [
    Robot("r1", (0.0, 6.0, 0.0), (0.08, -0.05, np.radians(1.5))),
    Robot("r2", (12.0, 6.0, np.pi), (-0.10, 0.04, np.radians(-2.0))),
    Robot("r3", (6.0, 0.0, np.pi / 2), (0.05, 0.10, np.radians(2.0))),
    Robot("r4", (6.0, 12.0, -np.pi / 2), (-0.06, -0.08, np.radians(-1.0))),
]

# Every scene under both namings: the replica (the default) and the rules (ablation).
pytestmark = pytest.mark.parametrize("naming", NAMINGS)


def one_id_each(run, workers, settle: int = 5) -> None:
    ids = {w.id: run.ids_of(w.id, settle=settle) for w in workers}
    for w, hs in ids.items():
        assert len(hs) == 1, f"worker {w} went by {sorted(hs)}"
    flat = [next(iter(hs)) for hs in ids.values()]
    assert len(set(flat)) == len(flat), f"two workers share an id: {ids}"


def test_two_workers_crossing_keep_their_ids(naming):
    a = Worker(1, line((3.0, 3.0), (9.0, 9.0), 60), RED)
    b = Worker(2, line((3.0, 9.0), (9.0, 3.0), 60), BLUE)
    run = run_scene(ROBOTS, [a, b], 70, seed=1, naming=naming)
    one_id_each(run, [a, b])
    assert run.agreement() == 1.0


def test_two_workers_dressed_alike_crossing_keep_their_ids_nearly_always(naming):
    # Where both stand on one spot in the same clothes a robot may swap them for a frame or
    # two; the velocity carries each name through the crossing.
    a = Worker(1, line((3.0, 3.0), (9.0, 9.0), 60), GREY)
    b = Worker(2, line((3.0, 9.0), (9.0, 3.0), 60), GREY)
    run = run_scene(ROBOTS, [a, b], 70, seed=1, naming=naming)
    assert run.majority_share(1) >= 0.97 and run.majority_share(2) >= 0.97
    for r in ROBOTS:
        assert run.main_id(1, r.id) != run.main_id(2, r.id)
    assert run.agreement() >= 0.95


def test_two_workers_side_by_side_stay_two(naming):
    a = Worker(1, line((2.0, 5.6), (10.0, 5.6), 80), RED)
    b = Worker(2, line((2.0, 6.4), (10.0, 6.4), 80), GREEN)
    run = run_scene(ROBOTS, [a, b], 90, seed=2, naming=naming)
    one_id_each(run, [a, b])
    assert run.agreement() == 1.0


def test_worker_leaving_the_hall_and_coming_back_keeps_the_id(naming):
    out = line((6.0, 6.0), (6.0, 11.0), 30)

    def path(k: int):
        if k < 40:
            return out(k)
        if k < 140:  # 10 s outside, beyond every robot's view and the trackers' 2 s gap
            return None
        return line((6.0, 11.0), (6.0, 6.0), 30, start=140)(k)

    w = Worker(1, path, BLUE)
    run = run_scene(ROBOTS, [w], 200, seed=3, naming=naming)
    one_id_each(run, [w])


def test_worker_entering_mid_episode_gets_a_new_id_the_others_keep_theirs(naming):
    a = Worker(1, line((4.0, 4.0), (8.0, 8.0), 100), RED)
    b = Worker(2, line((10.0, 2.0), (6.0, 9.0), 60, start=50), BLUE)
    run = run_scene(ROBOTS, [a, b], 120, seed=4, naming=naming)
    one_id_each(run, [a, b])
    assert run.agreement() >= 0.97  # the first frames of b: two robots may mint at once


def test_three_workers_dressed_alike_are_told_apart_by_where_they_walk(naming):
    ws = [Worker(1, line((2.0, 3.0), (10.0, 3.0), 80), GREY),
          Worker(2, line((10.0, 6.0), (2.0, 6.0), 80), GREY),
          Worker(3, line((6.0, 10.0), (6.0, 1.0), 80), GREY)]
    run = run_scene(ROBOTS, ws, 90, seed=5, naming=naming)
    for w in ws:
        assert run.majority_share(w.id) >= 0.97
    assert run.agreement() >= 0.95


def test_the_id_outlives_the_robot_that_minted_it(naming):
    w = Worker(1, line((3.0, 6.0), (9.0, 6.5), 150), GREEN)
    # r3 alone sees the worker first (the others are occluded for a second), mints, then dies.
    blind = {"r1", "r2", "r4"}
    robots = [Robot(r.id, r.pose, r.pose_error,
                    blind=(lambda k, _w, rid=r.id: rid in blind and k < 10)) for r in ROBOTS]
    run = run_scene(robots, [w], 150, seed=6, alive=lambda r, k: not (r == "r3" and k >= 30),
                    naming=naming)
    minted_by_r3 = run.names["r3"][0][1]
    for r in ("r1", "r2", "r4"):
        assert run.ids_of(1, r) == {minted_by_r3}


def test_two_robots_minting_at_once_converge_on_one_id(naming):
    w = Worker(1, line((4.0, 5.0), (8.0, 7.0), 60), RED)
    run = run_scene(ROBOTS[:2], [w], 60, seed=7, naming=naming)
    first = {r: run.names[r][0][1] for r in ("r1", "r2")}
    assert first["r1"] != first["r2"]  # same frame, no report yet: each mints
    final = {r: run.names[r][-1][1] for r in ("r1", "r2")}
    assert final["r1"] == final["r2"] and final["r1"] in first.values()
    # within merge_frames + 1 frames, then for good
    assert all(len(set(f[1] for f in (run.names["r1"][k], run.names["r2"][k]))) == 1
               for k in range(5, 60))


def test_the_robots_agree_with_30_percent_of_the_reports_lost(naming):
    # Each robot's seen of each frame is lost for each other robot with p = 0.3: names are
    # kept from frame to frame and the merges of the first frames land later (a lost report
    # restarts a merge's count), within a second; nobody diverges for good.
    a = Worker(1, line((3.0, 3.0), (9.0, 9.0), 60), RED)
    b = Worker(2, line((3.0, 9.0), (9.0, 3.0), 60), BLUE)
    c = Worker(3, line((10.0, 2.0), (6.0, 9.0), 60, start=20), GREEN)
    run = run_scene(ROBOTS, [a, b, c], 90, seed=8, drop=0.3, naming=naming)
    one_id_each(run, [a, b, c], settle=10)
    assert run.agreement(settle=10) == 1.0
    assert run.agreement() >= 0.98


def test_two_workers_dressed_alike_side_by_side_seen_first_at_once_end_with_one_name_each(naming):
    # Both robots see both workers from the first frame, so each mints two ids. Each worker
    # fits either of the other robot's two reports on its own (0.8 m apart, ~0.4 m of error):
    # only pairing the two tracks with the two reports together tells which merge is which.
    a = Worker(1, line((3.0, 5.6), (9.0, 5.6), 80), GREY)
    b = Worker(2, line((3.0, 6.4), (9.0, 6.4), 80), GREY)
    run = run_scene(ROBOTS[2:], [a, b], 90, seed=9, naming=naming)
    one_id_each(run, [a, b], settle=10)
    assert run.agreement(settle=10) == 1.0


def test_a_worker_back_next_to_a_same_dressed_one_takes_its_old_id_back(naming):
    # Worker 1 is out of every robot's view for 5 s (beyond the trackers' 2 s gap) and comes
    # back a metre from worker 2, dressed alike: too close to adopt an id at once, so its
    # track mints; once it walks off, nobody's live id explains it and its old id, dormant
    # since it vanished, does: the robots take that back (rule 6) instead of a second name.
    def path1(k: int):
        if k < 60:
            return line((3.0, 3.0), (5.0, 5.0), 40)(k)
        if k < 110:
            return None
        return line((6.2, 6.0), (9.0, 9.0), 50, start=110)(k)

    w1 = Worker(1, path1, GREY)
    w2 = Worker(2, line((7.0, 6.0), (7.0, 6.0), 1), GREY)
    run = run_scene(ROBOTS, [w1, w2], 200, seed=10, naming=naming)
    before = {f[1] for fs in run.names.values() for f in fs[20:60] if 1 in f}
    after = {f[1] for fs in run.names.values() for f in fs[180:] if 1 in f}
    assert len(before) == 1 and after == before
    assert run.ids_of(2) == {run.names["r1"][199][2]}
