"""The peer's identity step: seen messages carry where each worker is, in both modes, and
round-trip to the track reports the fleet ids are made of."""

from __future__ import annotations

import numpy as np
import pytest

from codec import decode_seen, encode
from peer.worker_ids import WorkerIds, reports_of
from sim_bridge.world import World


def _deliver(ids: dict[str, WorkerIds], msgs: list) -> None:
    """Every robot receives the others' seen messages."""
    for msg in msgs:
        for r, ident in ids.items():
            if msg.robot != r:
                ident.receive(msg)


def _errors(world: World, mode: str, frames: int = 30) -> tuple[list[float], WorkerIds]:
    wf = world.reset(seed=3)
    idents = {r: WorkerIds(r, mode) for r in world.robot_ids}
    errs = []
    for _ in range(frames):
        truth = {h.id: h.xy for h in wf.humans}
        sent = []
        for i, o in enumerate(wf.observations):
            own = idents[o.robot].own_frame(o, 1.0)
            msg = decode_seen(encode(own.seen))
            sent.append(msg)
            assert msg.humans.tolist() == sorted(set(own.obs.humans()))
            for h, d, p in zip(msg.humans, msg.det, msg.pos, strict=True):
                assert o.classes[d] == 0 and own.obs.tracks[d] == h
                errs.append(float(np.hypot(*(p - truth[int(wf.det_truth[i][d])]))))
            assert (msg.std > 0).all()
        _deliver(idents, sent)
        wf = world.step()
    return errs, idents


@pytest.mark.parametrize("mode,ids", [("frame", "oracle"), ("track", "anonymous")])
def test_seen_places_each_worker_near_the_truth(mode, ids):
    w = World(scenario=1, num_robots=3, num_humans=2, ids=ids, pose_noise=(0.1, 2.0))
    errs, _ = _errors(w, mode)
    assert errs and float(np.median(errs)) < 1.0


def test_seen_round_trips_to_track_reports():
    w = World(scenario=1, num_robots=2, num_humans=2, ids="anonymous")
    wf = w.reset(seed=5)
    ident = WorkerIds("r1")
    for _ in range(5):
        own = ident.own_frame(wf.observations[0], 2.0)
        wf = w.step()
    reps = reports_of(decode_seen(encode(own.seen)))
    assert [r.human for r in reps] == own.seen.humans.tolist()
    for r, h in zip(reps, own.seen.humans.tolist(), strict=True):
        assert r.robot == "r1" and r.human == h and r.since <= own.seen.frame
        assert r.xy.shape == (2,) and r.app.shape == (3,)


def test_unknown_identity_mode_or_naming_is_refused():
    from peer.config import PeerConfig

    with pytest.raises(ValueError, match="identity"):
        WorkerIds("r1", "oracle")
    with pytest.raises(ValueError, match="naming"):
        WorkerIds("r1", "track", "oracle")
    with pytest.raises(ValueError, match="--naming"):
        PeerConfig(robot="r1", naming="oracle")
    assert WorkerIds("r1", "track", "rules").stats()["naming"] == "rules"
    with pytest.raises(ValueError, match="detector kind"):
        WorkerIds("r1", "track", "replica", "onnx:model.onnx")


def test_the_detector_kind_picks_the_placement_in_both_identity_modes():
    from swarm.tracking.measure import PLACEMENTS

    for mode in ("track", "frame"):
        for kind in ("geometric", "pixels"):
            ids = WorkerIds("r1", mode, "replica", kind)
            assert ids.placement is PLACEMENTS[kind]
            if ids.ident is not None:
                assert ids.ident.placement is PLACEMENTS[kind]


def test_stats_count_what_the_rules_did():
    w = World(scenario=1, num_robots=2, num_humans=2, ids="anonymous")
    wf = w.reset(seed=5)
    ids = {r: WorkerIds(r) for r in w.robot_ids}
    for _ in range(20):
        seen = [ids[o.robot].own_frame(o, 1.0).seen for o in wf.observations]
        _deliver(ids, seen)
        wf = w.step()
    st = ids["r1"].stats()
    assert st["identity"] == "track" and st["naming"] == "replica"
    assert st["minted"] + st["adopted"] >= 1
    assert len(st["held"]) <= st["tracks"] and st["replica_tracks"] >= len(st["held"])
    assert WorkerIds("r1", "frame").stats() == {"identity": "frame"}


def _agreement_with_late_seen(late_frames: int, frames: int = 60) -> float:
    """Share of (frame, worker) pairs seen by two robots or more, over the last 20 frames,
    in which they use one fleet id, when every `seen` reaches the others late_frames late."""
    w = World(scenario=1, num_robots=3, num_humans=2, ids="anonymous", pose_noise=(0.1, 2.0))
    wf = w.reset(seed=7)
    ids = {r: WorkerIds(r) for r in w.robot_ids}
    in_flight: list[list] = []
    shared = agreed = 0
    for k in range(frames):
        names: dict[int, set[int]] = {}
        seers: dict[int, int] = {}
        sent = []
        for i, o in enumerate(wf.observations):
            own = ids[o.robot].own_frame(o, 1.0)
            sent.append(decode_seen(encode(own.seen)))
            for h, row in own.rows.items():
                worker = int(wf.det_truth[i][row])
                names.setdefault(worker, set()).add(h)
                seers[worker] = seers.get(worker, 0) + 1
        if k >= frames - 20:
            both = [wk for wk, n in seers.items() if n >= 2]
            shared += len(both)
            agreed += sum(len(names[wk]) == 1 for wk in both)
        in_flight.append(sent)
        if len(in_flight) > late_frames:
            _deliver(ids, in_flight.pop(0))
        wf = w.step()
    assert shared > 0
    return agreed / shared


def test_robots_agree_on_the_names_when_the_seen_messages_come_late():
    # 0.4 s late is past the merge rule's 2-frame window: each seen's frame tells the rules
    # how late the robot is (swarm/tracking/fleet.py, "Fresh"), and the ids still converge.
    assert _agreement_with_late_seen(0) >= 0.9
    assert _agreement_with_late_seen(4) >= 0.9
