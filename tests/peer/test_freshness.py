"""Own frames: one followed source (frame_jump), and never a stale vote or decision (late)."""

from __future__ import annotations

import time

from codec import encode
from peer import guard as G
from peer.follow import JUMP, RESTART, SOURCE, TAKE, FrameFollower

from .fakes import frame_msg
from .test_engine import kinds, make, own


def run(eng, clock, frames, source="sim"):
    for f in frames:
        own(eng, f, source=source)
        clock.t += 0.1
        eng.poll()


def test_forged_restart_from_another_source_is_counted_and_ignored():
    eng, clock, _out = make(peers=())
    run(eng, clock, range(30))
    own(eng, 0, source="forger")
    own(eng, 10**9, source="forger")
    own(eng, 30, source="forger")
    by = eng.rejected_by_reason()
    assert by[G.FRAME_JUMP] == 2 and by[G.SOURCE] == 1
    assert eng.episodes == 0 and eng.perception.resets == 0 and eng.last_frame == 29
    run(eng, clock, [30, 31])
    assert eng.frames_decided == 32
    run(eng, clock, [0])  # the followed source restarts: believed at once
    assert eng.episodes == 1 and eng.last_frame == 0


def test_anonymous_stream_believes_a_jump_only_when_it_goes_on():
    f = FrameFollower()
    assert [f.judge(i, None, i * 0.1) for i in range(5)] == [TAKE] * 5
    assert f.judge(0, None, 0.55) == JUMP  # a lone forged frame 0
    assert f.judge(5, None, 0.6) == TAKE  # the real stream goes on
    assert [f.judge(i, None, 0.6 + i * 0.01) for i in range(3)] == [JUMP, JUMP, RESTART]
    assert f.last == 2


def test_quiet_source_is_replaced_by_the_next_one():
    f = FrameFollower(idle_s=1.0)
    assert f.judge(40, "simA", 0.0) == TAKE
    assert f.judge(0, "simB", 0.5) == JUMP
    assert f.judge(41, "simB", 0.6) == SOURCE
    assert f.judge(0, "simB", 1.5) == RESTART and f.source == "simB"


def test_a_backlog_resumes_at_the_newest_frame():
    eng, clock, _out = make(peers=())
    run(eng, clock, range(10))
    eng.drain()
    batch = [(encode(frame_msg("r1", f, [1])), "sim") for f in range(10, 20)]
    eng.on_own_frames(batch)
    clock.t += 0.1
    eng.poll()
    sent = eng.drain()
    assert {m.frame for m in sent if m.KIND in ("vote", "decision")} == {17, 18, 19}
    assert eng.rejected_by_reason()[G.LATE] == 7


def test_a_frame_that_arrives_long_after_its_timestamp_is_late():
    eng, clock, _out = make(peers=())
    run(eng, clock, range(10))
    eng.drain()
    old = frame_msg("r1", 10, [1], ts=time.time() - 10.0)  # queued somewhere for 10 s
    eng.on_own_frames([(encode(old), "sim")])
    assert eng.rejected_by_reason()[G.LATE] == 1 and kinds(eng.drain()) == []
    run(eng, clock, [11])
    assert "decision" in kinds(eng.drain())


def test_a_round_frozen_past_the_bound_publishes_nothing():
    eng, clock, _out = make(peers=("r2",))
    run(eng, clock, range(5))
    eng.drain()
    own(eng, 5, source="sim")  # waits for r2's embedding ...
    sent = eng.drain()
    assert "vote" not in kinds(sent)
    clock.t += 10.0  # ... and the process is frozen for 10 s
    eng.poll()
    assert not [m for m in eng.drain() if m.KIND in ("vote", "decision")]
    assert eng.rejected_by_reason()[G.LATE] == 1
