"""Unit tests of the peer's plumbing that need no network: flags, config, membership, drops,
guard and the per-frame gathering."""

from __future__ import annotations

import argparse
import io
import json
import logging
import time

import numpy as np
import pytest

from peer import guard as G
from peer.config import PeerConfig
from peer.drops import DropInjector
from peer.gather import EMB, VOTE, FrameGather
from peer.logs import EventLog
from peer.membership import Membership
from peer.zenoh_args import add_zenoh_args, config_overrides, forward_args, parse_cfg_pair

from .fakes import delivered_round


def _parse(argv):
    p = argparse.ArgumentParser()
    add_zenoh_args(p)
    return p.parse_args(argv)


def test_zenoh_flags_become_json5_insertions():
    args = _parse(["--mode", "client", "-e", "tcp/127.0.0.1:7447", "-e", "tcp/127.0.0.1:7448",
                   "--listen", "tcp/127.0.0.1:0", "--no-multicast-scouting",
                   "--cfg", "transport/link/tx/lease:2000", "--cfg", 'metadata:{"a": "b:c"}'])
    ov = dict(config_overrides(args))
    assert json.loads(ov["mode"]) == "client"
    assert json.loads(ov["connect/endpoints"]) == ["tcp/127.0.0.1:7447", "tcp/127.0.0.1:7448"]
    assert json.loads(ov["listen/endpoints"]) == ["tcp/127.0.0.1:0"]
    assert json.loads(ov["scouting/multicast/enabled"]) is False
    assert ov["transport/link/tx/lease"] == "2000"
    assert ov["metadata"] == '{"a": "b:c"}'  # split at the first colon only
    fw = forward_args(args)
    assert "--no-multicast-scouting" in fw and "tcp/127.0.0.1:7447" not in fw


def test_zenoh_config_applies_short_lease_and_flags():
    from peer.zenoh_args import get_json, zenoh_config

    conf = zenoh_config(_parse(["--no-multicast-scouting", "-l", "tcp/127.0.0.1:0"]))
    assert get_json(conf, "transport/link/tx/lease") == 1000
    assert get_json(conf, "listen/endpoints") == ["tcp/127.0.0.1:0"]
    assert get_json(conf, "scouting/multicast/enabled") is False
    conf = zenoh_config(_parse(["--cfg", "transport/link/tx/lease:3000"]))
    assert get_json(conf, "transport/link/tx/lease") == 3000
    with pytest.raises(ValueError):
        zenoh_config(_parse(["--cfg", "no/such/key:1"]))


def test_zenoh_config_queues_16_data_batches_unless_the_file_says_otherwise(tmp_path):
    from peer.zenoh_args import DATA_QUEUE_KEY, get_json, zenoh_config

    assert get_json(zenoh_config(_parse([])), DATA_QUEUE_KEY) == 16
    conf = zenoh_config(_parse(["--cfg", f"{DATA_QUEUE_KEY}:4"]))
    assert get_json(conf, DATA_QUEUE_KEY) == 4
    f = tmp_path / "z.json5"
    f.write_text("{transport: {link: {tx: {queue: {size: {data: 3}}}}}}")
    assert get_json(zenoh_config(_parse(["--config", str(f)])), DATA_QUEUE_KEY) == 3


@pytest.mark.parametrize("bad", ["nocolon", ":1", "key:"])
def test_bad_cfg_pair(bad):
    with pytest.raises(ValueError):
        parse_cfg_pair(bad)


def test_peer_config_validation():
    PeerConfig(robot="r1")
    for kw in ({"robot": "r/1"}, {"robot": "r*"}, {"robot": "r1", "drop": 1.5},
               {"robot": "r1", "deadline_ms": 0}, {"robot": "r1", "fleet": "a b"},
               {"robot": "r1", "seed": -1}):
        with pytest.raises(ValueError):
            PeerConfig(**kw)


def test_membership_tracks_others_only():
    m = Membership("r1", clock=lambda: 0.0)
    assert m.put("r2") and not m.put("r2") and not m.put("r1")
    assert m.put("r3")
    assert m.peers() == ["r2", "r3"] and m.is_alive("r1") and m.is_alive("r2")
    assert m.delete("r2") and not m.delete("r2")
    assert m.peers() == ["r3"] and not m.is_alive("r2")
    assert (m.joins, m.leaves) == (2, 1)


def test_drops_are_seeded_per_robot_and_near_p():
    a = DropInjector(0.3, 7, "r1")
    b = DropInjector(0.3, 7, "r1")
    c = DropInjector(0.3, 7, "r2")
    da = [a.drop(EMB) for _ in range(4000)]
    assert da == [b.drop(EMB) for _ in range(4000)]
    assert da != [c.drop(EMB) for _ in range(4000)]
    assert 0.27 < np.mean(da) < 0.33 and a.total == sum(da) == a.by_kind[EMB]
    z = DropInjector(0.0, 7, "r1")
    assert not any(z.drop(VOTE) for _ in range(100)) and z.total == 0


def test_guard_reasons(caplog):
    alive = {"r2"}
    g = G.Guard("r1", is_alive=lambda r: r in alive, stale_frames=5, future_frames=10)
    ok = {"key_robot": "r2", "msg_robot": "r2", "human": 1}
    assert g.admit(EMB, frame=3, **ok) is None
    assert g.admit(EMB, frame=3, **ok) == G.REPLAY
    assert g.admit(VOTE, frame=3, **ok) is None  # another kind is not a replay
    assert g.admit(EMB, key_robot="r2", msg_robot="r3", frame=4, human=1) == G.MISMATCH
    assert g.admit(EMB, key_robot="r9", msg_robot="r9", frame=4, human=1) == G.UNKNOWN_ROBOT
    g.advance(100)
    assert g.admit(EMB, frame=90, **ok) == G.STALE
    assert g.admit(EMB, frame=111, **ok) == G.FUTURE
    assert g.admit(EMB, frame=96, **ok) is None
    assert g.as_dict() == {G.MISMATCH: 1, G.UNKNOWN_ROBOT: 1, G.REPLAY: 1, G.STALE: 1,
                           G.FUTURE: 1}
    assert g.total == 5


def test_rejection_logging_is_rate_limited(caplog):
    t = [0.0]
    g = G.Guard("r1", is_alive=lambda r: True, clock=lambda: t[0])
    with caplog.at_level(logging.DEBUG, logger="peer.guard"):
        for _ in range(50):
            g.reject(G.NONFINITE, EMB, "nan")
        t[0] = 1.5
        g.reject(G.NONFINITE, EMB, "nan")
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 2 and "+49 similar suppressed" in lines[1]
    assert g.by_reason[G.NONFINITE] == 51


def _gather():
    return FrameGather(deadline_s=0.04, vote_deadline_s=0.04)


def test_gather_completes_when_all_live_peers_delivered():
    g = _gather()
    g.add(EMB, "r2", 5, 1, "e2")  # before our own frame: buffered
    rnd = g.start(5, {1}, {"r2", "r3"}, now=0.0)
    assert rnd.emb_from(1) == {"r2": "e2"}
    assert g.ready(0.001) == []
    g.add(EMB, "r3", 5, 1, "e3")
    steps = g.ready(0.002)
    assert [s.action for s in steps] == ["decide"] and not rnd.emb_timed_out
    rnd.start_votes(0.002)
    assert rnd.voters == {"r2", "r3"}
    g.add(VOTE, "r2", 5, 1, "v2")
    assert g.ready(0.003) == []
    g.add(VOTE, "r3", 5, 1, "v3")
    assert [s.action for s in g.ready(0.004)] == ["conclude"]
    g.finish(rnd)
    assert g.add(VOTE, "r3", 5, 1, "v3") is False and g.late == 1


def test_gather_deadline_and_silent_peer_not_awaited_for_votes():
    g = _gather()
    rnd = g.start(7, {1}, {"r2", "r3"}, now=10.0)
    g.add(EMB, "r2", 7, 1, "e2")
    assert g.next_deadline(10.0) == pytest.approx(10.04)
    assert g.ready(10.03) == []
    steps = g.ready(10.041)
    assert steps and rnd.emb_timed_out
    rnd.start_votes(10.041)
    assert rnd.voters == {"r2"}  # r3 said nothing: it probably does not see anyone
    g.add(VOTE, "r2", 7, 1, "v2")
    assert [s.action for s in g.ready(10.042)] == ["conclude"]


def test_gather_peer_leaving_completes_round():
    g = _gather()
    rnd = g.start(1, {1}, {"r2", "r3"}, now=0.0)
    g.add(EMB, "r2", 1, 1, "e2")
    assert g.ready(0.001) == []
    g.peer_left("r3")
    assert [s.action for s in g.ready(0.002)] == ["decide"] and not rnd.emb_timed_out


def test_gather_alone_decides_at_once_and_rounds_stay_in_order():
    g = _gather()
    r1 = g.start(1, {1}, {"r2"}, now=0.0)
    r2 = g.start(2, {1}, set(), now=0.01)
    # Frame 2 has nobody to wait for, but frame 1 must be decided first.
    assert g.ready(0.011) == []
    steps = g.ready(0.05)
    assert [(s.action, s.round.frame) for s in steps] == [("decide", 1), ("decide", 2)]
    assert r1.emb_timed_out and not r2.emb_timed_out


def test_gather_force_before_ends_older_rounds():
    g = _gather()
    rnd = g.start(1, {1}, {"r2"}, now=0.0)
    steps = g.ready(0.001, force_before=2)
    assert steps and steps[0].round is rnd and rnd.emb_timed_out


def test_gather_seeing_nobody_waits_for_any_message_of_each_peer():
    g = _gather()
    rnd = g.start(3, set(), {"r2"}, now=0.0)
    assert g.ready(0.001) == []
    g.add(EMB, "r2", 3, 4, "e")
    assert [s.action for s in g.ready(0.002)] == ["decide"]
    rnd.start_votes(0.002)
    assert g.ready(0.003) == []  # r2 sees human 4: its vote is awaited
    g.add(VOTE, "r2", 3, 4, "v")
    assert [s.action for s in g.ready(0.004)] == ["conclude"]
    assert rnd.vote_humans() == {4}


def test_gather_bounds_its_buffers():
    g = FrameGather(deadline_s=0.04, vote_deadline_s=0.04, max_pending=4)
    for f in range(100, 110):
        for j in range(10):
            g.add(EMB, f"r{j}", f, 1, "e")
    assert len(g.pending) <= 4 and all(len(v) <= 4 for v in g.pending.values())


def test_gather_waits_grace_only_for_peers_unlikely_to_deliver():
    g = FrameGather(deadline_s=0.04, vote_deadline_s=0.04, grace_s=0.005)
    r0 = g.start(0, {1}, {"r2", "r3"}, now=0.0)
    assert r0.likely is None  # first round: everyone is awaited to the deadline
    g.add(EMB, "r2", 0, 1, "e")
    assert g.ready(0.01) == []
    assert [s.action for s in g.ready(0.05)] == ["decide"] and r0.emb_timed_out
    r0.start_votes(0.05)
    g.add(VOTE, "r2", 0, 1, "v")
    assert [s.action for s in g.ready(0.05)] == ["conclude"]
    g.finish(r0)
    # Frame 1: r2 delivered human 1 last time (likely), r3 did not (grace only).
    r1 = g.start(1, {1}, {"r2", "r3"}, now=1.0)
    assert r1.waiting_for(1.001) == {"r2", "r3"}
    assert r1.waiting_for(1.006) == {"r2"}
    g.add(EMB, "r2", 1, 1, "e")
    assert g.ready(1.004) == []  # r3 still within its grace
    steps = g.ready(1.006)
    assert [s.action for s in steps] == ["decide"] and not r1.emb_timed_out
    # r3 comes into view: it delivers inside the grace and is then used and awaited.
    r1.start_votes(1.006)
    g.finish(r1)
    r2 = g.start(2, {1}, {"r2", "r3"}, now=2.0)
    g.add(EMB, "r2", 2, 1, "e")
    g.add(EMB, "r3", 2, 1, "e")
    assert [s.action for s in g.ready(2.001)] == ["decide"]
    r2.start_votes(2.001)
    assert r2.voters == {"r2", "r3"}
    assert g.next_deadline(2.001) == pytest.approx(2.08)  # phase-1 deadline + vote deadline


def test_gather_new_peer_is_awaited_to_the_deadline():
    g = FrameGather(deadline_s=0.04, vote_deadline_s=0.04, grace_s=0.005)
    r0 = g.start(0, set(), {"r2"}, now=0.0)
    g.add(EMB, "r2", 0, 1, "e")
    r0.start_votes(0.0)
    g.finish(r0)
    r1 = g.start(1, set(), {"r2", "r4"}, now=1.0)  # r4 joined: no history about it
    assert r1.likely is None and r1.waiting_for(1.01) == {"r2", "r4"}


def _two_rounds(g, t0=0.0):
    r0 = g.start(0, {1}, {"r2", "r3"}, now=t0)
    g.add(EMB, "r2", 0, 1, "e", t0 + 0.001)
    r0.start_votes(t0 + 0.05)
    g.finish(r0)
    return g.start(1, {1}, {"r2", "r3"}, now=t0 + 1.0)


def test_next_deadline_is_never_in_the_past_while_waiting():
    g = FrameGather(deadline_s=0.04, vote_deadline_s=0.04, grace_s=0.005)
    _two_rounds(g)
    # Grace for r3 is over at 1.005; r2 (likely) is still awaited: wake at the hard deadline,
    # not at a moment already past (that would spin the loop).
    assert g.next_deadline(1.010) == pytest.approx(1.04)
    assert g.next_deadline(1.001) == pytest.approx(1.005)


def test_adaptive_margins_after_the_latest_arrival():
    g = FrameGather(deadline_s=0.04, vote_deadline_s=0.04)  # adaptive
    assert g.margins() is None  # nothing learnt yet: fixed rule, everyone to the deadline
    g.lags.extend([0.010] * 30)  # likely margin = 1.5 * 10 ms + 1 ms
    g.spreads.extend([0.001] * 20)  # unlikely margin = 1.5 * 1 ms + 0.5 ms
    assert g.margins() == pytest.approx((0.016, 0.002))
    r1 = _two_rounds(g)  # frame 1: r2 likely (delivered frame 0), r3 not
    assert (r1.margin_likely_s, r1.margin_unlikely_s) == pytest.approx((0.016, 0.002))
    assert r1.waiting_for(1.0015) == {"r2", "r3"}
    assert r1.waiting_for(1.0025) == {"r2"}  # r3: 2 ms after our start, nobody else came
    g.add(EMB, "r2", 1, 1, "e", 1.003)  # the likely one, at +3 ms: r3 gets 2 ms after it
    assert r1.waiting_for(1.0045) == {"r3"}
    assert g.ready(1.004) == [] and g.next_deadline(1.004) == pytest.approx(1.005)
    steps = g.ready(1.0051)
    assert [s.action for s in steps] == ["decide"] and not r1.emb_timed_out
    r1.start_votes(1.0051)
    assert r1.missing == ["r3"] and r1.voters == {"r2"}
    # Phase 2: r2 was heard, so its vote gets the likely margin after our own vote.
    assert r1.vote_waiting_for(1.02) == {"r2"} and r1.vote_waiting_for(1.027) == set()
    assert [s.action for s in g.ready(1.027)] == ["conclude"] and r1.vote_timed_out


def test_adaptive_likely_peer_that_goes_silent_costs_a_margin_not_the_deadline():
    g = FrameGather(deadline_s=0.04, vote_deadline_s=0.04)
    g.lags.extend([0.002] * 30)  # likely margin 1.5 * 2 + 1 = 4 ms
    g.spreads.extend([0.001] * 20)
    delivered_round(g)
    r1 = g.start(1, {1}, {"r2", "r3"}, now=1.0)
    g.add(EMB, "r2", 1, 1, "e", 1.002)  # r3 (likely) says nothing: it no longer sees
    assert g.ready(1.0055) == []
    assert [s.action for s in g.ready(1.0061)] == ["decide"]  # 2 ms + 4 ms, not 40 ms
    assert not r1.emb_timed_out


def test_adaptive_only_vote_is_waited_for_to_the_vote_deadline():
    g = FrameGather(deadline_s=0.04, vote_deadline_s=0.04)
    g.lags.extend([0.002] * 30)  # likely margin 4 ms
    g.spreads.extend([0.001] * 20)
    rnd = g.start(0, set(), {"r2"}, now=0.0)  # we see nobody
    g.add(EMB, "r2", 0, 7, "e", 0.002)
    assert [s.action for s in g.ready(0.003)] == ["decide"]
    rnd.start_votes(0.003)
    # r2's vote would be our only ballot for human 7: waited for up to 40 + 40 ms.
    assert g.ready(0.030) == [] and g.next_deadline(0.030) == pytest.approx(0.08)
    g.add(VOTE, "r2", 0, 7, "v", 0.045)
    assert [s.action for s in g.ready(0.045)] == ["conclude"] and not rnd.vote_timed_out


def test_deferred_event_log_holds_lines_and_json_until_flush():
    out = io.StringIO()
    log = EventLog("r1", json_lines=True, stream=out, defer=True)
    assert log.pending_s() == 0.0
    log.mode(1, 7, "ego", "collective-2", ["r2"])
    log.decision(human=1, frame=7, pred=np.int64(2), n=2)
    assert out.getvalue() == "" and log.pending_s() >= 0.0
    t_events = time.time()
    log.flush()
    lines = [json.loads(x) for x in out.getvalue().splitlines()]
    assert [e["event"] for e in lines] == ["mode", "decision"]
    assert lines[1]["pred"] == 2 and all(e["t"] <= t_events for e in lines)
    assert log.pending_s() == 0.0
    text = io.StringIO()
    EventLog("r1", stream=text).mode(1, 8, "ego", "collective-2", ["r2"])  # not deferred
    assert "frame=8 mode ego -> collective-2" in text.getvalue()
