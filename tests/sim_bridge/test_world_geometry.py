"""The world's physics: occlusion, collision-free paths, who moves, what the labels mean."""

import json

import numpy as np

from sim_bridge.layout import LAYOUT_DIR, parse_layout
from sim_bridge.planner import _distance_to_polygon
from sim_bridge.world import HUMAN_RADIUS_M, World
from swarm.classes import ObjectClass


def _occlusion_layout(with_wall: bool) -> dict:
    raw = json.loads((LAYOUT_DIR / "default.json").read_text())
    # One robot at the west wall looking east; the CNC machine straight ahead, 6 m away.
    raw["robots"][0] = {"id": "r1", "pose": [0.8, 6.5, 0], "patrol": [[0.8, 6.5], [0.8, 5.5]]}
    for st in raw["stations"]:
        if st["name"] == "manufacturing":
            st["objects"][0]["xy"] = [7.5, 6.5]
    raw["obstacles"] = [{"kind": "wall", "xy": [4.0, 6.5], "size_m": [0.3, 4.0],
                         "height_m": 3.0}] if with_wall else []
    return raw


def _cnc_detections(with_wall: bool, frames: int = 60) -> int:
    layout = parse_layout(_occlusion_layout(with_wall))
    w = World(2, num_robots=1, layout=layout)
    hits = 0
    wf = w.reset(seed=0)
    for _ in range(frames):
        hits += int((wf.observations[0].classes == ObjectClass.CNC_MACHINE).any())
        wf = w.step()
    return hits


def test_object_behind_an_obstacle_is_never_detected():
    assert _cnc_detections(with_wall=True) == 0
    # The same machine without the wall in the way is seen most of the time.
    assert _cnc_detections(with_wall=False) > 40


def test_walks_never_cross_obstacles_or_furniture():
    for scenario in (2, 3):
        w = World(scenario, num_robots=1, num_humans=2)
        blocks = [o.footprint() for o in w.obstacles] + [o.footprint() for o in w.layout.objects]
        w.reset(seed=3)
        xs = []
        for _ in range(900):
            wf = w.step()
            xs.extend(h.xy for h in wf.humans)
        xs = np.array(xs)
        for fp in blocks:
            assert _distance_to_polygon(xs, fp).min() > HUMAN_RADIUS_M - 0.05


def test_walking_speed_is_human():
    w = World(2)
    w.reset(seed=4)
    pos = np.array([w.step().humans[0].xy for _ in range(600)])
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=1) * 10.0
    assert speed.max() < 2.2
    assert 0.7 < np.percentile(speed, 90) < 1.8


def test_robots_move_only_in_scenario_3():
    for scenario, moves in ((1, False), (2, False), (3, True)):
        w = World(scenario)
        w.reset(seed=1)
        # The true poses: the reported ones drift with the localisation error.
        poses = np.array([w.step().true_poses for _ in range(80)])
        travelled = np.abs(np.diff(poses[:, :, :2], axis=0)).sum()
        assert (travelled > 1.0) == moves, scenario


def test_label_switch_means_heading_for_the_new_station():
    w = World(2)
    spots = w.layout.station_spots()
    w.reset(seed=7)
    frames = [w.step().humans[0] for _ in range(3000)]
    labels = np.array([h.label for h in frames])
    pos = np.array([h.xy for h in frames])
    changes = np.flatnonzero(np.diff(labels)) + 1
    assert len(changes) >= 5
    for c in changes:
        if c + 30 >= len(frames) or np.any(labels[c:c + 30] != labels[c]):
            continue  # a second change of mind within the three seconds
        new = spots[labels[c]]
        # Three seconds after the switch the worker is closer to the new station.
        assert np.linalg.norm(pos[c + 30] - new) < np.linalg.norm(pos[c] - new)


def test_dwelling_worker_is_at_the_labelled_station():
    w = World(1)
    spots = w.layout.station_spots()
    w.reset(seed=9)
    for _ in range(1500):
        h = w.step().humans[0]
        if not h.walking:
            assert np.linalg.norm(h.xy - spots[h.label]) < 2.5


def test_every_station_is_visited():
    w = World(3)
    w.reset(seed=2)
    labels = {w.step().humans[0].label for _ in range(3000)}
    assert labels == {0, 1, 2, 3}


def test_close_stations_are_close():
    w = World(3)
    d = np.linalg.norm(w.layout.station_spots()[2] - w.layout.station_spots()[3])
    assert 2.0 <= d <= 3.0
