"""Real processes: a second holder of a robot id is refused, a frozen peer resumes fresh."""

from __future__ import annotations

import bisect
import signal
import subprocess
import threading
import time

import pytest

from codec import decode_decision, decode_vote

from .fakes import frame_msg as synth_frame
from .procs import (
    ROOT,
    FramePublisher,
    child_env,
    endpoint,
    free_port,
    open_session,
    peer_argv,
    spawn,
)

pytestmark = pytest.mark.timeout(180)


def test_a_second_peer_with_a_running_robot_id_exits_2(bank_path, log_dir):
    # As in the demo: r1 listens, the others connect to it and gossip meshes them.
    hub = endpoint(free_port())
    r1 = spawn("r1-hub", peer_argv("r1", listen=hub, weights=bank_path), log_dir)
    first = None
    try:
        r1.wait_for(lambda evs: any(e.get("event") == "start" for e in evs), 90)
        first = spawn("r2-first", peer_argv("r2", listen=endpoint(0), connect=hub,
                                           weights=bank_path), log_dir)
        first.wait_for(lambda evs: any(e.get("event") == "start" for e in evs), 90)
        second = subprocess.run(
            peer_argv("r2", listen=endpoint(0), connect=hub, weights=bank_path),
            capture_output=True, text=True, timeout=90, env=child_env(), cwd=str(ROOT))
        assert second.returncode == 2, second.stderr
        assert "robot id r2 is already in use in fleet default" in second.stderr
        assert "Traceback" not in second.stderr
        assert first.p.poll() is None  # the first one goes on
        # Another fleet is another namespace: the same id is free there.
        other = spawn("r2-other-fleet", peer_argv("r2", listen=endpoint(0), connect=hub,
                                                 weights=bank_path, extra=["--fleet", "f2"]),
                     log_dir)
        try:
            other.wait_for(lambda evs: any(e.get("event") == "start" for e in evs), 90)
        finally:
            assert other.stop() == 0
    finally:
        stopped = [p for p in (first, r1) if p is not None]
        codes = [p.stop() for p in stopped]
    # A stop that hung shows its stacks (swarm_cli.signals) in the tail of its stderr.
    assert codes == [0, 0], {p.name: p.stderr_tail(6000) for p in stopped}


def test_a_peer_frozen_for_10_s_publishes_nothing_stale_after_it_resumes(bank_path, log_dir):
    late_frames = 2
    hub = endpoint(free_port())
    # A live r2 (the test's token) that never delivers, and long deadlines: r1 always has a
    # round waiting when it is frozen. A lease longer than the freeze keeps the link up.
    peer = spawn("r1-frozen", peer_argv("r1", listen=hub, weights=bank_path,
                                       extra=["--late-frames", str(late_frames),
                                              "--deadline-ms", "1000",
                                              "--vote-deadline-ms", "1000",
                                              "--lease-ms", "60000"]), log_dir)
    session = None
    pub = None
    published: list[tuple[float, int]] = []  # (unix time, frame index) as they left
    heard: list[tuple[float, str, int]] = []  # (unix time, kind, frame) of r1's votes/decisions
    lock = threading.Lock()

    def on_out(sample) -> None:
        kind = str(sample.key_expr).split("/")[-2]
        dec = decode_vote if kind == "vote" else decode_decision
        with lock:
            heard.append((time.time(), kind, int(dec(sample.payload.to_bytes()).frame)))

    try:
        peer.wait_for(lambda evs: any(e.get("event") == "start" for e in evs), 90)
        session = open_session(hub)
        token = session.liveliness().declare_token("swarm/default/alive/r2")
        peer.wait_for(lambda evs: any(e.get("event") == "peers" and "r2" in e["alive"]
                                      for e in evs), 30)
        subs = [session.declare_subscriber(k, on_out)
                # any worker: the peer names the frames' person with its own fleet id
                for k in ("swarm/default/robot/r1/vote/*", "swarm/default/robot/r1/decision/*")]
        frames = [{"r1": synth_frame("r1", i, [1])} for i in range(400)]
        pub = FramePublisher(session, frames, on_frame=lambda i: published.append(
            (time.time(), i))).start()
        peer.wait_for(lambda evs: sum(e.get("event") == "decision" for e in evs) >= 20, 60)
        peer.signal(signal.SIGSTOP)
        k_stop = pub.sent
        # 10 s of frames pass while it is frozen (the publisher's own clock, not a sleep).
        while pub.sent < k_stop + 100 and not pub.done.is_set():
            pub.done.wait(0.1)
        t_cont = time.time()
        peer.signal(signal.SIGCONT)
        k_cont = pub.sent
        peer.wait_for(lambda evs: any(e.get("event") == "decision"
                                      and e["frame"] >= k_cont + 20 for e in evs), 60)
        pub.stop.set()
        pub.join(5)
        for s in subs:
            s.undeclare()
        token.undeclare()
    finally:
        if pub is not None:
            pub.stop.set()
        peer.signal(signal.SIGCONT)
        code = peer.stop()
        if session is not None:
            session.close()
    assert code == 0

    times = [t for t, _ in published]

    def newest_published(t: float) -> int:
        i = bisect.bisect_right(times, t)
        return published[i - 1][1] if i else -1

    # Its JSON log: every decision made after the resume is about a fresh frame. A frame
    # arriving now may be decided up to a round's life (the bound plus one period) later.
    after = [e for e in peer.kind("decision") if e["t"] >= t_cont]
    assert after, "no decision after the resume"
    slack = late_frames + 2
    stale = [(e["frame"], newest_published(e["t"])) for e in after
             if e["frame"] < newest_published(e["t"]) - slack]
    assert not stale, stale
    assert min(e["frame"] for e in after) >= k_cont - slack
    # What went out on the wire after the resume, votes included.
    with lock:
        out = [(t, kind, f) for t, kind, f in heard if t >= t_cont]
    assert {kind for _, kind, _ in out} == {"vote", "decision"}
    assert all(f >= newest_published(t) - slack - 1 for t, _, f in out), out[:10]
    # The frozen round (and any backlog) was dropped and counted, not decided.
    final = peer.kind("summary")[-1]
    print(f"\nfrozen at frame {k_stop}, resumed at {k_cont}; first decision after: frame "
          f"{min(e['frame'] for e in after)}; rejected {final['rejected_by_reason']}")
    assert final["rejected_by_reason"].get("late", 0) >= 1, final["rejected_by_reason"]


def _infos_of(session, robot: str) -> list[dict]:
    import json

    import zenoh

    out = []
    for reply in session.get(f"swarm/default/robot/{robot}/info", timeout=2.0,
                             consolidation=zenoh.ConsolidationMode.NONE):
        if reply.ok is not None:
            out.append(json.loads(reply.ok.payload.to_string()))
    return out


def test_two_holders_of_one_id_that_meet_later_both_log_it_and_the_younger_yields(
        bank_path, log_dir):
    from .procs import poll_until

    a_ep, b_ep = endpoint(free_port()), endpoint(free_port())
    older = spawn("r2-older", peer_argv("r2", listen=a_ep, weights=bank_path), log_dir)
    younger = None
    session = None
    pub = None
    try:
        older.wait_for(lambda evs: any(e.get("event") == "start" for e in evs), 90)
        # Two partitions: the second r2 has no link to the first when it starts.
        younger = spawn("r2-younger", peer_argv("r2", listen=b_ep, weights=bank_path), log_dir)
        younger.wait_for(lambda evs: any(e.get("event") == "start" for e in evs), 90)
        # The partition heals: a session linked to both, and gossip links the two.
        import json

        import zenoh

        conf = zenoh.Config()
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", json.dumps([endpoint(0)]))
        conf.insert_json5("connect/endpoints", json.dumps([a_ep, b_ep]))
        session = zenoh.open(conf)
        for p in (older, younger):
            p.wait_for(lambda evs: any(e.get("event") == "clash" for e in evs), 30)
        assert older.kind("clash")[0]["publishing"] is True
        assert younger.kind("clash")[0]["publishing"] is False
        infos = poll_until(lambda: (lambda got: got if len(got) == 2 and all(
            i["conflict"] for i in got) else None)(_infos_of(session, "r2")), 10)
        by_zid = {i["zid"]: i for i in infos}
        old_info = by_zid[older.kind("start")[0]["zid"]]
        young_info = by_zid[younger.kind("start")[0]["zid"]]
        assert old_info["conflict"]["publishing"] and not young_info["conflict"]["publishing"]
        assert old_info["conflict"]["other_zid"] == young_info["zid"]
        for p in (older, younger):
            assert "another live peer holds robot id r2" in p.stderr_tail(4000)
        # The younger one decides but publishes nothing; the older one speaks for r2.
        frames = [{"r2": synth_frame("r2", i, [1])} for i in range(30)]
        pub = FramePublisher(session, frames).start()
        pub.join(20)
        infos = poll_until(lambda: (lambda got: got if len(got) == 2 and all(
            i["frames_received"] >= 10 for i in got) else None)(_infos_of(session, "r2")), 15)
        by_zid = {i["zid"]: i for i in infos}
        assert by_zid[young_info["zid"]].get("muted", 0) > 0
        assert by_zid[old_info["zid"]].get("muted", 0) == 0
        assert by_zid[old_info["zid"]]["tx"].get("decision", 0) > 0
    finally:
        if pub is not None:
            pub.stop.set()
        if session is not None:
            session.close()
        codes = [p.stop() for p in (older, younger) if p is not None]
    assert codes == [0, 0]
