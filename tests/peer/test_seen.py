"""The `seen` message in the peer: it goes through drops and the guard like any other message,
and the gather waits for exactly what each peer announced (no clock advances: no waiting)."""

from __future__ import annotations

from codec import encode, seen_key
from peer import guard as G
from peer.gather import EMB, SEEN, VOTE, FrameGather

from .fakes import delivered_round, seen_msg
from .test_engine import emb, kinds, make, own, vote


def _gather(**kw):
    return FrameGather(deadline_s=0.04, vote_deadline_s=0.04, **kw)


def seen(eng, robot, frame, humans=()):
    msg = seen_msg(robot, frame, humans)
    eng.on_sample(seen_key("default", robot), encode(msg))


def test_gather_peer_announcing_no_humans_is_not_waited_for():
    g = _gather()
    g.add(SEEN, "r2", 4, -1, [], 0.0)  # before our own frame: buffered, then used
    rnd = g.start(4, {1}, {"r2", "r3"}, now=0.0)
    assert rnd.waiting_for(0.0) == {"r3"}  # r3 is silent so far
    g.add(SEEN, "r3", 4, -1, [1], 0.0)
    assert rnd.waiting_for(0.0) == {"r3"}  # it announced human 1: its embedding is awaited
    g.add(EMB, "r3", 4, 1, "e3", 0.001)
    steps = g.ready(0.001)
    assert [s.action for s in steps] == ["decide"] and not rnd.emb_timed_out
    rnd.start_votes(0.001)
    assert rnd.voters == {"r3"} and rnd.silent == [] and rnd.missing == []
    assert g.ready(0.001) == []
    g.add(VOTE, "r3", 4, 1, "v3", 0.002)
    assert [s.action for s in g.ready(0.002)] == ["conclude"] and not rnd.vote_timed_out


def test_gather_everyone_announcing_nothing_decides_at_once_even_in_fixed_mode():
    g = _gather(grace_s=0.04)  # fixed: a silent peer would be waited for 40 ms
    rnd = g.start(0, set(), {"r2", "r3"}, now=5.0)
    assert g.ready(5.0) == []
    g.add(SEEN, "r2", 0, -1, [], 5.0)
    g.add(SEEN, "r3", 0, -1, [], 5.0)
    assert [s.action for s in g.ready(5.0)] == ["decide"]
    rnd.start_votes(5.0)
    assert rnd.voters == set() and [s.action for s in g.ready(5.0)] == ["conclude"]


def test_gather_announced_human_we_do_not_see_waits_only_for_its_vote():
    g = _gather()
    rnd = g.start(2, {1}, {"r2"}, now=0.0)
    g.add(SEEN, "r2", 2, -1, [5], 0.0)
    # Phase 1: we do not see human 5, so r2's embedding of it is not needed.
    assert [s.action for s in g.ready(0.0)] == ["decide"]
    rnd.start_votes(0.0)
    assert rnd.voters == {"r2"}
    assert g.ready(0.01) == []  # phase 2: its vote on 5 is all we would have for 5
    g.add(VOTE, "r2", 2, 5, "v", 0.011)
    assert [s.action for s in g.ready(0.011)] == ["conclude"] and rnd.vote_humans() == {1, 5}


def test_gather_lost_seen_falls_back_to_the_deadline_rules():
    g = _gather(grace_s=0.005)
    delivered_round(g)
    r1 = g.start(1, {1}, {"r2", "r3"}, now=1.0)
    g.add(SEEN, "r3", 1, -1, [], 1.0)  # r3 no longer sees human 1; r2's seen is lost
    # r2 delivered human 1 last round (likely): waited for to the deadline, r3 not at all.
    assert r1.waiting_for(1.03) == {"r2"}
    g.add(EMB, "r2", 1, 1, "e", 1.031)
    assert [s.action for s in g.ready(1.031)] == ["decide"]
    r1.start_votes(1.031)
    assert r1.silent == ["r2"] and r1.voters == {"r2"}


def test_gather_seen_in_phase_two_names_the_votes_to_wait_for():
    g = _gather()
    rnd = g.start(3, set(), {"r2"}, now=0.0)
    g.add(EMB, "r2", 3, 7, "e", 0.001)
    assert [s.action for s in g.ready(0.001)] == ["decide"]
    rnd.start_votes(0.001)
    assert g.add(SEEN, "r2", 3, -1, [7, 8], 0.002) is True  # not late: phase 2 uses it
    g.add(VOTE, "r2", 3, 7, "v7", 0.003)
    assert g.ready(0.003) == []  # human 8 announced too
    g.add(VOTE, "r2", 3, 8, "v8", 0.004)
    assert [s.action for s in g.ready(0.004)] == ["conclude"]
    g.finish(rnd)
    assert g.add(SEEN, "r2", 3, -1, [7], 0.005) is False and g.late == 1


def test_engine_sends_seen_first_and_decides_without_waiting_on_empty_announcements():
    eng, _clock, _out = make()
    flushed = []
    eng.publish_now = lambda: flushed.append(kinds(eng.drain()))
    own(eng, 0, humans=(1, 3))
    assert flushed == [["seen"]]  # published on its own, before the embeddings
    assert kinds(eng.drain()) == ["embedding", "embedding"]
    seen(eng, "r2", 0, [])
    seen(eng, "r3", 0, [3])
    assert eng.drain() == []  # r3's embedding of human 3 is announced
    emb(eng, "r3", 0, human=3)
    sent = eng.drain()
    assert [(m.KIND, m.human, m.mode) for m in sent] == [("vote", 1, "ego"),
                                                         ("vote", 3, "collective-2")]
    vote(eng, "r3", 0, human=3)
    sent = eng.drain()
    assert [(m.KIND, m.human, m.voters) for m in sent] == [("decision", 1, ("r1",)),
                                                           ("decision", 3, ("r1", "r3"))]
    assert eng.counters()["rx"] == {"embedding": 1, "frame": 1, "seen": 2, "vote": 1}


def test_seen_goes_through_the_guard_and_the_drops():
    eng, _clock, _out = make()
    own(eng, 30)
    seen(eng, "r2", 30, [1])
    seen(eng, "r2", 30, [1])  # replay
    seen(eng, "r9", 30, [1])  # no liveliness token
    seen(eng, "r2", 5, [1])  # stale
    eng.on_sample(seen_key("default", "r2"), encode(seen_msg("r3", 30, [])))  # spoofed
    eng.on_sample(seen_key("default", "r2"), b"\x92\x01\x02")  # not a map
    eng.on_sample(seen_key("default", "r1"), encode(seen_msg("r1", 30, [])))  # our own key
    assert eng.rejected_by_reason() == {G.REPLAY: 1, G.UNKNOWN_ROBOT: 1, G.STALE: 1,
                                   "mismatch": 1, "schema": 1, G.SPOOF: 1}
    assert eng.gather.rounds[30].seen == {"r2": frozenset({1})}
    dropper, _c, _o = make(drop=1.0)
    own(dropper, 0)
    seen(dropper, "r2", 0, [])
    assert dropper.drops.by_kind == {"seen": 1} and dropper.gather.rounds[0].seen == {}
