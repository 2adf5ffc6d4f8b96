"""Pieces of the node without a network: queue priority, the key filter, the clash book."""

from __future__ import annotations

import time

from peer import guard as G
from peer.identity import ClashWatch
from peer.node import PeerNode

from .test_engine import make


def test_control_items_jump_the_data_queue():
    eng, _clock, _out = make(peers=("r2",))
    node = PeerNode(eng, None)
    for i in range(3):
        node._put(node.data, ("data", f"k{i}", b""))
    node._put(node.control, ("live", "swarm/default/alive/r3", True))
    assert node._next(0.0)[0] == "live"
    assert [node._next(0.0)[1] for _ in range(3)] == ["k0", "k1", "k2"]
    assert node._next(0.0) is None


def test_own_frames_waiting_together_come_as_one_batch():
    eng, _clock, _out = make(peers=())
    node = PeerNode(eng, None)
    node._put(node.data, ("data", "k", b""))
    for i in range(3):
        node._put(node.control, ("frame", b"f%d" % i, "sim"))
    first = node._next(0.0)
    batch = node._frame_batch((first[1], first[2]))
    assert [p for p, _ in batch] == [b"f0", b"f1", b"f2"]
    assert node._next(0.0)[0] == "data" and node._next(0.0) is None


def test_key_filter_sheds_spoofs_and_strangers_and_counts_them():
    eng, _clock, _out = make(peers=("r2",))
    calls = []
    eng.keyfilter.on_spoof = lambda: calls.append(1)
    kf = eng.keyfilter
    assert not kf.admit("swarm/default/robot/r1/embedding/1")  # our own key, from elsewhere
    assert not kf.admit("swarm/default/robot/r9/vote/1")  # no token
    assert kf.admit("swarm/default/robot/r2/seen")
    assert kf.admit("swarm/default/robot/x/nonsense")  # the loop counts it (key)
    assert calls == [1]
    assert eng.rejected_by_reason() == {G.SPOOF: 1, G.UNKNOWN_ROBOT: 1}


def test_of_two_holders_the_younger_yields_and_the_clash_expires(monkeypatch):
    now = time.time()
    old = ClashWatch("r2", "aaaa", started=now - 100)
    young = ClashWatch("r2", "bbbb", started=now)
    old.on_info({"zid": "bbbb", "started_unix": now})
    young.on_info({"zid": "aaaa", "started_unix": now - 100})
    young.on_info({"zid": "bbbb", "started_unix": now})  # its own reply: no clash
    assert not old.muted and young.muted
    assert old.as_dict()["publishing"] and not young.as_dict()["publishing"]
    t = time.monotonic()
    monkeypatch.setattr("peer.identity.time.monotonic", lambda: t + 60.0)
    young.tick()
    assert young.conflict is None and not young.muted
