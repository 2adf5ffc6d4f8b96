"""The per-sender budget: floods and unannounced humans are shed before model time."""

from __future__ import annotations

import random

from codec import encode, seen_key
from peer import guard as G

from .fakes import seen_msg
from .test_engine import emb, make, own, vote


def seen(eng, robot, frame, humans):
    eng.on_sample(seen_key("default", robot), encode(seen_msg(robot, frame, humans)))


def test_flood_of_random_humans_is_shed_and_never_reaches_the_model():
    eng, clock, _out = make(peers=("r2", "r3"))
    rng = random.Random(0)
    for f in range(20):
        seen(eng, "r2", f, [1])
        seen(eng, "r3", f, [1])
        own(eng, f)
        for _ in range(200):  # 2000 a second at 10 Hz, inside the accepted window
            robot = rng.choice(["r2", "r3"])
            emb(eng, robot, max(0, f + rng.randint(-5, 20)), human=rng.randint(2, 10**6))
        emb(eng, "r2", f)
        emb(eng, "r3", f)
        vote(eng, "r2", f)
        vote(eng, "r3", f)
        clock.t += 0.1
        eng.poll()
    by = eng.rejected_by_reason()
    assert by[G.FLOOD] + by[G.UNANNOUNCED] >= 0.95 * 20 * 200
    assert eng.frames_decided == 20
    decided_humans = {h for _f, h, _o in eng.perception.decided}
    assert decided_humans == {1}  # no model call for a flooded human
    assert all(others == ("r2", "r3") for _f, _h, others in eng.perception.decided)


def test_embedding_before_the_seen_is_taken_back_when_the_seen_does_not_name_it():
    eng, clock, _out = make(peers=("r2",), grace_ms=40)
    emb(eng, "r2", 5, human=9)  # buffered: our frame 5 is not here yet
    emb(eng, "r2", 5, human=1)
    seen(eng, "r2", 5, [1])
    assert eng.rejected_by_reason()[G.UNANNOUNCED] == 1
    emb(eng, "r2", 5, human=8)  # after the seen: shed at once
    assert eng.rejected_by_reason()[G.UNANNOUNCED] == 2
    own(eng, 5, humans=(1, 9))
    clock.t += 0.05
    eng.poll()
    assert (5, 9, ()) in eng.perception.decided and (5, 1, ("r2",)) in eng.perception.decided


def test_a_robot_without_seen_may_deliver_a_few_humans_a_frame():
    eng, _clock, _out = make(peers=("r2",))
    for h in range(10):
        emb(eng, "r2", 3, human=h)
    # No announcement yet: one human plus the slack pass, the rest is a flood.
    assert eng.rejected_by_reason()[G.FLOOD] == 7


def test_unknown_robot_is_rejected_before_decoding():
    eng, _clock, _out = make(peers=())
    eng.on_sample("swarm/default/robot/r9/embedding/1", b"\xc1garbage")
    assert eng.rejected_by_reason() == {G.UNKNOWN_ROBOT: 1}
