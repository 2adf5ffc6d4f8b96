"""The decision logic without a network: an Engine with a fake clock and fake perception."""

from __future__ import annotations

import io
import json

import msgpack
import numpy as np

from codec import embedding_key, encode, frame_key, vote_key
from peer import guard as G
from peer.config import PeerConfig
from peer.engine import Engine
from peer.logs import EventLog

from .fakes import FakePerception, emb_msg, frame_msg, vote_msg


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def make(peers=("r2", "r3"), **kw):
    clock = Clock()
    out = io.StringIO()
    kw.setdefault("identity", "frame")  # the fakes name their workers: no tracking here
    cfg = PeerConfig(robot="r1", log_json=True, **kw)
    eng = Engine(cfg, FakePerception(), EventLog("r1", json_lines=True, stream=out), clock=clock)
    for p in peers:
        eng.on_liveliness(f"swarm/default/alive/{p}", True)
    return eng, clock, out


def own(eng, frame, humans=(1,), source=None):
    eng.on_sample(frame_key("default", "r1"), encode(frame_msg("r1", frame, list(humans))),
                  source=source)


def emb(eng, robot, frame, human=1, **kw):
    payload = encode(emb_msg(robot, frame, human, **kw))
    eng.on_sample(embedding_key("default", robot, human), payload)


def vote(eng, robot, frame, human=1, **kw):
    eng.on_sample(vote_key("default", robot, human), encode(vote_msg(robot, frame, human, **kw)))


def events(out, kind=None):
    evs = [json.loads(line) for line in out.getvalue().splitlines()]
    return [e for e in evs if kind is None or e["event"] == kind]


def kinds(msgs):
    return [m.KIND for m in msgs]


def test_full_round_with_two_peers():
    eng, _clock, out = make()
    own(eng, 0)
    assert kinds(eng.drain()) == ["seen", "embedding"]
    emb(eng, "r2", 0)
    assert eng.drain() == []  # still waiting for r3
    emb(eng, "r3", 0)
    sent = eng.drain()
    assert kinds(sent) == ["vote"] and sent[0].mode == "collective-3"
    vote(eng, "r2", 0, pred=2)
    vote(eng, "r3", 0, pred=2)
    sent = eng.drain()
    assert kinds(sent) == ["decision"]
    d = sent[0]
    assert d.voters == ("r1", "r2", "r3") and d.n == 3 and d.mode == "collective-3"
    modes = events(out, "mode")
    assert modes == [{**modes[0], "human": 1, "frame": 0, "from": "none",
                      "to": "collective-3", "peers": ["r2", "r3"]}]
    dec = events(out, "decision")[0]
    assert dec["seen"] and dec["n"] == 3 and dec["vote"] == 3 % 4 and not dec["emb_timeout"]
    assert eng.frames_decided == 1 and eng.counters()["mode_frames"] == {"collective-3": 1}


def test_deadline_falls_back_and_mode_changes_are_logged():
    eng, clock, out = make()
    own(eng, 0)
    emb(eng, "r2", 0)
    emb(eng, "r3", 0)
    vote(eng, "r2", 0)
    vote(eng, "r3", 0)
    eng.drain()
    clock.t += 0.1
    own(eng, 1)
    emb(eng, "r2", 1)
    clock.t += 0.039
    eng.poll()
    assert kinds(eng.drain()) == ["seen", "embedding"]
    clock.t += 0.002  # past the 40 ms deadline
    eng.poll()
    sent = eng.drain()
    assert kinds(sent) == ["vote"] and sent[0].mode == "collective-2"
    assert eng.next_deadline() is not None
    vote(eng, "r2", 1)
    # r3 voted last frame: its embedding may have been lost, so its vote is still awaited ...
    assert eng.drain() == []
    clock.t += 0.08  # ... until the vote deadline (phase-1 deadline + 40 ms)
    eng.poll()
    sent = eng.drain()
    assert kinds(sent) == ["decision"] and sent[0].voters == ("r1", "r2")
    m = events(out, "mode")[-1]
    assert (m["from"], m["to"], m["frame"], m["peers"]) == ("collective-3", "collective-2", 1,
                                                            ["r2"])
    assert eng.switches == 1


def test_unseen_human_decided_from_votes_only():
    eng, _clock, out = make(peers=("r2",))
    own(eng, 0, humans=())
    assert kinds(eng.drain()) == ["seen"]  # seeing nobody is announced too
    emb(eng, "r2", 0, human=5)
    vote(eng, "r2", 0, human=5, pred=3)
    sent = eng.drain()
    assert kinds(sent) == ["decision"] and sent[0].pred == 3 and sent[0].voters == ("r2",)
    dec = events(out, "decision")[0]
    assert not dec["seen"] and dec["vote"] is None
    # The fake was asked to decide (and record the peer's embedding) for the unseen human.
    assert (0, 5, ("r2",)) in eng.perception.decided


def _raw(msg):
    return msgpack.unpackb(encode(msg), raw=False)


def test_bad_payloads_are_counted_and_never_reach_the_model():
    eng, _clock, _out = make()
    k2 = embedding_key("default", "r2", 1)
    own(eng, 40)
    eng.drain()
    eng.on_sample(k2, b"\xc1garbage")  # not msgpack
    m = _raw(emb_msg("r2", 40, 1))
    m["emb"] = np.full(128, np.nan, np.float32).tobytes()
    eng.on_sample(k2, msgpack.packb(m))  # NaN
    m = _raw(emb_msg("r2", 40, 1))
    m["emb"] = np.zeros(64, np.float32).tobytes()
    eng.on_sample(k2, msgpack.packb(m))  # short embedding
    m = _raw(emb_msg("r2", 40, 1))
    m["v"] = 99
    eng.on_sample(k2, msgpack.packb(m))  # wrong version
    eng.on_sample(k2, encode(emb_msg("r3", 40, 1)))  # spoofed: r3's payload on r2's key
    emb(eng, "r9", 40)  # no liveliness token
    emb(eng, "r2", 40 - 30)  # stale
    emb(eng, "r2", 40 + 500)  # far future
    eng.on_sample(embedding_key("default", "r1", 1), encode(emb_msg("r1", 40, 1)))  # our key
    eng.on_sample("swarm/default/robot/r2/embedding/x", b"")  # not a contract key
    eng.on_sample(frame_key("default", "r1"), b"\x00")  # broken own frame
    emb(eng, "r2", 40)
    emb(eng, "r2", 40)  # replay
    by = eng.rejected_by_reason()
    assert by == {"undecodable": 1, "schema": 1, "nonfinite": 1, "size": 1, "version": 1,
                  "mismatch": 1, G.UNKNOWN_ROBOT: 1, G.STALE: 1, G.FUTURE: 1, G.SPOOF: 1, G.KEY: 1,
                  G.REPLAY: 1}
    assert eng.counters()["rejected"] == 12
    # Deciding goes on with the one good embedding.
    emb(eng, "r3", 40)
    assert kinds(eng.drain()) == ["vote"]
    assert eng.perception.decided[-1] == (40, 1, ("r2", "r3"))
    assert eng.errors == 0


def test_drop_all_means_ego_and_counted():
    eng, clock, _out = make(drop=1.0)
    own(eng, 0)
    emb(eng, "r2", 0)
    emb(eng, "r3", 0)
    assert eng.drops.by_kind == {"embedding": 2}
    clock.t += 0.05
    eng.poll()
    sent = eng.drain()
    assert kinds(sent)[:3] == ["seen", "embedding", "vote"] and sent[2].mode == "ego"


def test_peer_leaving_ends_the_wait():
    eng, _clock, _out = make()
    own(eng, 0)
    emb(eng, "r2", 0)
    eng.drain()
    eng.on_liveliness("swarm/default/alive/r3", False)
    sent = eng.drain()
    assert kinds(sent) == ["vote"] and sent[0].mode == "collective-2"
    assert eng.membership.peers() == ["r2"]


def test_new_episode_and_own_frame_replay():
    eng, clock, _out = make(peers=())
    for f in range(30):
        own(eng, f, source="sim")
        clock.t += 0.1
        eng.poll()
    assert eng.frames_decided == 30
    own(eng, 29, source="sim")
    assert eng.rejected_by_reason()[G.REPLAY] == 1
    own(eng, 0, source="sim")
    assert eng.episodes == 1 and eng.perception.resets == 1 and eng.last_frame == 0


def test_late_embedding_recorded_for_later_windows():
    eng, clock, _out = make(peers=("r2",))
    own(eng, 0)
    clock.t += 0.05
    eng.poll()  # decided ego
    emb(eng, "r2", 0)
    assert eng.perception.recorded == [(0, 1, ("r2",))]
    assert eng.gather.late == 1
