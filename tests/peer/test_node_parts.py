"""Pieces of the node without a network: queue priority, the key filter, the clash book."""

from __future__ import annotations

import threading
import time

from peer import guard as G
from peer.identity import ClashWatch
from peer.inbox import DATA, Inbox
from peer.node import PeerNode

from .test_engine import make


def test_control_items_jump_the_data_queue():
    inbox = Inbox(max_data=10)
    for i in range(3):
        assert inbox.put_data((DATA, f"k{i}", b""))
    inbox.put(("live", "swarm/default/alive/r3", True))
    control, data = inbox.take(0.0)
    assert [c[0] for c in control] == ["live"]
    assert [d[1] for d in data] == ["k0", "k1", "k2"]
    assert inbox.take(0.0) == ([], [])


def test_a_full_inbox_sheds_data_but_never_control():
    inbox = Inbox(max_data=2)
    assert inbox.put_data((DATA, "k0", b"")) and inbox.put_data((DATA, "k1", b""))
    assert not inbox.put_data((DATA, "k2", b""))
    inbox.put(("frame", b"f", "sim"))
    control, data = inbox.take(0.0)
    assert [c[0] for c in control] == ["frame"] and [d[1] for d in data] == ["k0", "k1"]


def test_take_waits_for_the_first_item_only_up_to_its_timeout():
    inbox = Inbox(max_data=10)
    threading.Timer(0.01, inbox.put, args=(("live", "k", True),)).start()
    control, _ = inbox.take(5.0)  # returns when the item comes, not after 5 s
    assert control == [("live", "k", True)]
    assert inbox.take(0.02) == ([], [])


def test_own_frames_waiting_together_come_as_one_batch():
    eng, _clock, _out = make(peers=())
    calls = []
    eng.on_own_frames = lambda batch: calls.append(("frames", batch))
    eng.on_sample = lambda key, payload, checked: calls.append(("sample", key, checked))
    node = PeerNode(eng, None)
    node.inbox.put_data((DATA, "k", b""))
    for i in range(3):
        node.inbox.put(("frame", b"f%d" % i, "sim"))
    node._handle(*node.inbox.take(0.0))
    assert calls == [("frames", [(b"f0", "sim"), (b"f1", "sim"), (b"f2", "sim")]),
                     ("sample", "k", True)]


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


def test_injected_loss_comes_first_in_the_callback_and_costs_no_budget():
    eng, _clock, _out = make(peers=("r2",), drop=1.0)
    for _ in range(200):  # far beyond r2's allowance for humans it never announced
        assert not eng.keyfilter.admit("swarm/default/robot/r2/embedding/7", eng.drops)
    assert eng.drops.by_kind == {"embedding": 200}
    assert eng.rejected_by_reason() == {}  # lost on the link: nothing counted against r2
    assert eng.keyfilter.admit("swarm/default/robot/r2/seen")  # without loss: on to the loop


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
