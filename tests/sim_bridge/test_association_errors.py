"""Where the names go wrong, on hand-built events (frame, robot, worker, fleet id, track)."""

from __future__ import annotations

import pytest

from sim_bridge.association_errors import (
    KINDS,
    error_kinds,
    naming_report,
    tracks_named_by_truth,
)


def test_each_wrong_name_gets_its_kind():
    ev = []
    for k in range(10):  # worker 1 is 5 for both robots, worker 2 is 8
        ev += [(k, 0, 1, 5, 1), (k, 1, 1, 5, 1), (k, 0, 2, 8, 2)]
    ev += [(10, 0, 1, 7, 3), (10, 1, 1, 5, 1)]  # robot 0 calls worker 1 by a second id: disputed
    ev += [(11, 0, 1, 7, 3), (11, 1, 1, 7, 4)]  # both do: fleet-wide
    ev += [(12, 0, 2, 5, 2), (12, 1, 1, 5, 1)]  # worker 2 under worker 1's id; nobody uses 8
    ev += [(13, 0, 2, 5, 2), (13, 1, 2, 8, 5)]  # the same while robot 1 uses 8: disputed
    got = error_kinds(ev)
    assert got == {"ok": 30 + 1 + 1 + 1, "second_id_disputed": 1, "second_id_fleet_wide": 2,
                   "other_worker_id_fleet_wide": 1, "other_worker_id_disputed": 1}


def test_the_trackers_bound_charges_a_tracks_own_swap_only():
    # Robot 0's track 1 follows worker 1 for 20 frames, then worker 2 for 5 (a tracker swap);
    # the fleet names are irrelevant here.
    ev = [(k, 0, 1, 99, 1) for k in range(20)] + [(k, 0, 2, 99, 1) for k in range(20, 25)]
    mot = tracks_named_by_truth(ev, robots=1)
    assert [hyp for _, _, hyp in mot] == [[1]] * 20 + [[1]] * 5  # named by worker 1
    report = naming_report([ev], robots=1)
    assert report["idf1_tracks"] == pytest.approx(20 / 25)
    # Track-level naming of a clean episode is perfect whatever the fleet ids were.
    clean = [(k, r, w, 1000 + k, w) for k in range(10) for r in range(2) for w in (1, 2)]
    assert naming_report([clean], robots=2)["idf1_tracks"] == pytest.approx(1.0)


def test_the_report_gives_shares_of_all_named_detections():
    ev = [(k, 0, 1, 5, 1) for k in range(9)] + [(9, 0, 1, 6, 2)]
    report = naming_report([ev], robots=1)
    assert set(report) == {"idf1_tracks", *KINDS}
    assert report["second_id_fleet_wide"] == pytest.approx(0.1)
    assert report["second_id_disputed"] == report["other_worker_id_disputed"] == 0.0
