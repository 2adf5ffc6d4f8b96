"""The replica naming (swarm/tracking/replica.py) on hand-built reports: births, the majority
exchange, the older name, late reports, the renames it hands the perception."""

from __future__ import annotations

import numpy as np
import pytest

from swarm.tracking import RobotIdentity, TrackReport
from swarm.tracking.fleet import FleetConfig, FleetIds, mint_id
from swarm.tracking.replica import FleetReplica, ReplicaConfig
from swarm.tracking.tracker import Track

GREY = np.array([0.5, 0.5, 0.5])


def own_track(tid: int, xy: tuple[float, float], frame: int) -> Track:
    """One of our tracks, seen this frame at ``xy``, standing, 0.1 m std."""
    P = np.diag([0.01, 0.01, 0.05, 0.05])
    return Track(tid, np.array([xy[0], xy[1], 0.0, 0.0]), P, GREY.copy(), born=0, last=frame)


def report(robot: str, frame: int, human: int, born: int, xy: tuple[float, float],
           vel: tuple[float, float] = (0.0, 0.0)) -> TrackReport:
    return TrackReport(robot, frame, human, born, np.array(xy, float), np.array(vel, float),
                       0.15, GREY.copy(), born)


def run(f: FleetReplica, frames: range, spots: list[tuple[float, float]],
        others: dict[str, list[tuple[int, int]]]) -> list[tuple[list[int], dict[int, int]]]:
    """Our robot sees a worker at each of ``spots`` every frame; each other robot reports, at
    the same spots and for the same frame, the names ``others[robot]`` (human, born).
    Returns each frame's ids and renames."""
    out = []
    for k in frames:
        tracks = [own_track(i + 1, xy, k) for i, xy in enumerate(spots)]
        ids, renames, reps = f.assign(k, tracks, tracks)
        assert [r.human for r in reps] == ids and len(set(ids)) == len(ids)
        out.append((ids, renames))
        f.receive([report(robot, k, h, b, xy) for robot, names in others.items()
                   for (h, b), xy in zip(names, spots, strict=True)])
    return out


def test_a_new_worker_gets_a_minted_id_and_keeps_it():
    f = FleetReplica("r1")
    got = run(f, range(10, 20), [(2.0, 2.0)], {})
    minted = mint_id("r1", 10, 1)
    assert all(ids == [minted] for ids, _ in got)
    assert all(not renames for _, renames in got)
    assert f.minted == 1 and len(f.replica.tracks) == 1


def test_the_majority_of_the_other_robots_renames_a_track_after_majority_frames():
    f = FleetReplica("r1", ReplicaConfig(majority_frames=3))
    mine = mint_id("r1", 10, 1)
    theirs = (mine + 1, 10)  # minted at the same frame, a larger id: not older
    got = run(f, range(10, 20), [(2.0, 2.0)], {r: [theirs] for r in ("r2", "r3", "r4")})
    ids = [i[0] for i, _ in got]
    # Frame 10's reports reach the replica at 11: the third frame of them (12's, taken at
    # 13) renames the replica track, and frame 13's detection takes the new name.
    assert ids[:3] == [mine] * 3 and ids[3:] == [theirs[0]] * 7
    assert got[3][1] == {mine: theirs[0]}
    assert f.exchanged == 1 and f.converged == 0


def test_one_robot_against_our_name_is_no_majority():
    f = FleetReplica("r1")
    mine = mint_id("r1", 10, 1)
    got = run(f, range(10, 20), [(2.0, 2.0)], {"r2": [(mine + 1, 10)], "r3": [(mine, 10)]})
    assert all(ids == [mine] for ids, _ in got) and f.exchanged == 0


def test_names_are_exchanged_never_duplicated():
    f = FleetReplica("r1")
    a, b = mint_id("r1", 10, 1), mint_id("r1", 10, 2)
    spots = [(2.0, 2.0), (6.0, 6.0)]
    # The other three call the worker at our first spot by our second name and vice versa.
    got = run(f, range(10, 20), spots, {r: [(b, 10), (a, 10)] for r in ("r2", "r3", "r4")})
    assert got[0][0] == [a, b] and got[-1][0] == [b, a]
    swap = next(renames for _, renames in got if renames)
    assert swap == {a: b, b: a}
    names = [n.human for n in f.names.values()]
    assert sorted(names) == sorted({a, b})


def test_an_older_name_wins_after_older_frames():
    f = FleetReplica("r1", ReplicaConfig(older_frames=2))
    mine = mint_id("r1", 10, 1)
    got = run(f, range(10, 20), [(2.0, 2.0)], {"r2": [(77, 3)]})
    ids = [i[0] for i, _ in got]
    assert ids[0] == mine and ids[-1] == 77 and f.converged == 1


def test_a_birth_does_not_take_a_name_another_replica_track_holds():
    f = FleetReplica("r1")
    # r2 and r3 each report a worker under one name, 6 m apart: two workers, one name.
    f.assign(10, [], [])
    f.receive([report("r2", 10, 5, 1, (2.0, 2.0)), report("r3", 10, 5, 1, (8.0, 8.0))])
    f.assign(11, [], [])
    humans = sorted(n.human for n in f.names.values())
    assert len(humans) == 2 and 5 in humans and f.fresh == 1
    fresh = next(h for h in humans if h != 5)
    assert fresh == mint_id("r3", 10, 5, salt=1)  # what every replica derives alike


def test_a_late_report_is_taken_with_the_next_frame_carried_on_by_its_velocity():
    f = FleetReplica("r1")
    f.assign(10, [], [])
    f.assign(11, [], [])  # frame 10 taken: nothing yet
    f.receive([report("r2", 10, 5, 1, (2.0, 2.0), vel=(1.0, 0.0))])
    f.assign(12, [], [])  # frame 11 taken, with r2's of 10 one frame on
    assert f.late == 1
    (t,) = f.replica.tracks
    assert t.xy == pytest.approx([2.1, 2.0])
    f.receive([report("r2", 10, 5, 1, (2.0, 2.0))])  # again: r2's frame 10 is taken
    f.assign(13, [], [])
    assert f.dropped == 1


def test_replicas_fed_the_same_reports_hold_the_same_names():
    reps = [report("r2", 10, 5, 1, (2.0, 2.0)), report("r3", 10, 9, 4, (2.05, 2.0)),
            report("r3", 10, 8, 2, (6.0, 6.0))]
    a, b = FleetReplica("r1"), FleetReplica("r4")
    for f in (a, b):
        f.assign(10, [], [])
        f.receive(reps)
        f.assign(11, [], [])
    assert sorted(n.key for n in a.names.values()) == sorted(n.key for n in b.names.values())


def test_config_is_validated_and_identity_refuses_the_other_namings_config():
    with pytest.raises(ValueError, match="majority_frames"):
        ReplicaConfig(majority_frames=0)
    with pytest.raises(ValueError, match="adopt_chi2"):
        ReplicaConfig(adopt_chi2=0.0)
    with pytest.raises(TypeError, match="ReplicaConfig"):
        RobotIdentity("r1", fleet=FleetConfig())
    with pytest.raises(ValueError, match="naming"):
        RobotIdentity("r1", naming="oracle")
    assert isinstance(RobotIdentity("r1", fleet=FleetConfig(), naming="rules").fleet, FleetIds)
    assert isinstance(RobotIdentity("r1").fleet, FleetReplica)


def test_a_worker_back_after_every_replica_lost_it_takes_its_remembered_name():
    cfg = ReplicaConfig(max_gap_s=1.0, memory_s=60.0)
    f = FleetReplica("r1", cfg)
    first = run(f, range(10, 20), [(2.0, 2.0)], {})
    name = first[-1][0][0]
    for k in range(20, 60):  # out of every view 4 s: the replica track ends
        f.assign(k, [], [])
    assert not f.replica.tracks and name in f.dormant
    t = own_track(7, (3.0, 2.5), 60)  # a new own track, a metre from where it went
    ids, _, reps = f.assign(60, [t], [t])
    assert ids == [name] and reps[0].human == name and f.revived == 1
    assert name not in f.dormant or f.names == {}


def test_two_remembered_names_that_both_fit_give_a_new_one():
    f = FleetReplica("r1", ReplicaConfig(max_gap_s=1.0))
    got = run(f, range(10, 20), [(2.0, 2.0), (2.6, 2.0)], {})
    for k in range(20, 60):
        f.assign(k, [], [])
    assert set(f.dormant) == set(got[-1][0])
    t = own_track(7, (2.3, 2.0), 60)
    ids, _, _ = f.assign(60, [t], [t])
    assert ids[0] not in f.dormant and f.revived == 0 and f.minted == 3


def test_the_replica_is_predicted_on_through_frames_nobody_reports():
    f = FleetReplica("r1")
    for k in (10, 11):  # r2 sees a worker walking at 1 m/s in frames 10 and 11
        f.assign(k, [], [])
        f.receive([report("r2", k, 5, 1, (2.0 + 0.1 * (k - 10), 2.0), vel=(1.0, 0.0))])
    f.assign(12, [], [])  # frame 11 taken
    (t,) = f.replica.tracks
    x, vx, var = float(t.s[0]), float(t.s[2]), float(t.P[0, 0])
    assert vx > 0.1
    for k in (13, 14, 15):  # nobody reports frames 12-14
        f.assign(k, [], [])
    # Predicted on to frame 14, three steps: moved at its velocity, less certain.
    assert float(t.s[0]) == pytest.approx(x + 3 * 0.1 * vx)
    assert float(t.P[0, 0]) > var


def test_a_step_takes_the_namings_prediction_and_ends_where_it_would_have():
    # The naming predicts the replica's tracks on to the own frame; the next step predicts
    # them to that same frame and takes those states. Two replicas, one of which forgets the
    # naming's prediction before every step: the same tracks, states and names.
    walk = [(2.0 + 0.1 * k, 2.0) for k in range(12)]
    a, b = FleetReplica("r1"), FleetReplica("r1")
    for k in range(12):
        for f in (a, b):
            if f is b:
                f._ahead = None
            t = own_track(1, walk[k], k)
            t.s[2] = 1.0
            f.assign(k, [t], [t])
            f.receive([report("r2", k, 7, 0, (walk[k][0], 2.1), vel=(1.0, 0.0))])
    assert a._ahead is not None and a._ahead[1] == 11
    assert [t.id for t in a.replica.tracks] == [t.id for t in b.replica.tracks]
    for ta, tb in zip(a.replica.tracks, b.replica.tracks, strict=True):
        np.testing.assert_allclose(ta.s, tb.s, rtol=1e-12)
        np.testing.assert_allclose(ta.P, tb.P, rtol=1e-12)
    assert {n.key for n in a.names.values()} == {n.key for n in b.names.values()}
