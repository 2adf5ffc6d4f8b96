"""Four real ``swarm peer`` processes on loopback; the test process plays the sim.

One module-scoped swarm serves every test (process start-up is the expensive part); each test
starts its own episode at frame 0, which every peer takes as a new episode. Order matters
only for the last test, which stops a peer with SIGINT.
"""

from __future__ import annotations

import contextlib
import json
import signal
import time

import msgpack
import numpy as np
import pytest

from codec import (
    SCHEMA_VERSION,
    decode_frame,
    embedding_key,
    encode,
    frame_key,
    vote_key,
)
from peer.frames import observation_from_msg
from peer.info import fetch_infos
from sim_bridge.bridge import frame_msg
from swarm.consensus import consensus

from .fakes import emb_msg, vote_msg
from .fakes import frame_msg as synth_frame
from .procs import (
    Child,
    FramePublisher,
    alive_robots,
    endpoint,
    free_port,
    open_session,
    peer_argv,
    poll_until,
    spawn,
)

pytestmark = pytest.mark.timeout(120)

ROBOTS = ["r1", "r2", "r3", "r4"]
# Generous fixed waits: the equality test must not depend on how loaded the machine is. The
# frames here carry their workers' ids (oracle sim frames, synthetic ones): the peers trust
# them; tests/peer/test_association_processes.py runs peers that track.
PEER_FLAGS = ["--deadline-ms", "90", "--vote-deadline-ms", "90", "--grace-ms", "90",
              "--identity", "frame"]


class Swarm:
    def __init__(self, bank: str, log_dir, flags: list[str] | None = None) -> None:
        self.flags = PEER_FLAGS if flags is None else flags
        self.bank = bank
        self.log_dir = log_dir
        self.port = free_port()
        self.hub = endpoint(self.port)
        self.procs: dict[str, Child] = {}
        self.session = None

    def argv(self, robot: str) -> list[str]:
        if robot == "r1":
            return peer_argv(robot, listen=self.hub, weights=self.bank, extra=self.flags)
        return peer_argv(robot, listen=endpoint(0), connect=self.hub, weights=self.bank,
                         extra=self.flags)

    def start(self, robot: str) -> Child:
        p = spawn(robot, self.argv(robot), self.log_dir)
        self.procs[robot] = p
        return p

    def close(self) -> None:
        # Every child is stopped even if stopping one fails (a slow reap on a loaded machine
        # must not leave the others running).
        with contextlib.ExitStack() as stack:
            for p in self.procs.values():
                stack.callback(p.stop)
            if self.session is not None:
                stack.callback(self.session.close)


def start_swarm(sw: Swarm) -> Swarm:
    """Start the four peers (r1 the hub) and wait until each sees the three others."""
    sw.start("r1").wait_for(lambda ev: any(e["event"] == "start" for e in ev), 60)
    for r in ROBOTS[1:]:
        sw.start(r)
    for r in ROBOTS[1:]:
        sw.procs[r].wait_for(lambda ev: any(e["event"] == "start" for e in ev), 60)
    sw.session = open_session(sw.hub)
    poll_until(lambda: alive_robots(sw.session) == ROBOTS, 15)
    for r in ROBOTS:
        sw.procs[r].wait_for(lambda ev: any(
            e["event"] == "peers" and len(e["alive"]) == 3 for e in ev), 15)
    return sw


@pytest.fixture(scope="module")
def swarm(bank_path, log_dir):
    sw = Swarm(bank_path, log_dir)
    try:
        yield start_swarm(sw)
    finally:
        sw.close()


def decisions(proc: Child, since: float = 0.0) -> list[dict]:
    return [e for e in proc.kind("decision") if e["_rx"] >= since]


def test_example_clients_see_four_tokens_and_four_infos(swarm):
    s = swarm.session
    # What z_get_liveliness and z_get do: default target and consolidation.
    tokens = sorted(str(r.ok.key_expr) for r in
                    s.liveliness().get("swarm/default/alive/**", timeout=3.0) if r.ok)
    assert tokens == [f"swarm/default/alive/{r}" for r in ROBOTS]
    replies = [r for r in s.get("swarm/default/robot/*/info", timeout=3.0) if r.ok]
    assert len(replies) == 4
    infos = {json.loads(r.ok.payload.to_string())["robot"]: json.loads(r.ok.payload.to_string())
             for r in replies}
    assert sorted(infos) == ROBOTS
    for r, info in infos.items():
        assert info["fleet"] == "default"
        assert info["alive_peers"] == [x for x in ROBOTS if x != r]
        for key in ("frames", "modes", "rejected", "rejected_by_reason", "dropped",
                    "dropped_by_kind", "models"):
            assert key in info
        assert info["models"]["bank"] == "swarm-bank/1"


def _world_frames(n: int, seed: int = 1, scenario: int = 3) -> list[dict]:
    from sim_bridge.world import World

    # Oracle ids: the robots' votes on "human 1" must be about the same worker (until the
    # peers associate workers themselves); the default pose noise stays.
    w = World(scenario=scenario, num_robots=4, num_humans=1, ids="oracle")
    wf = w.reset(seed=seed)
    out = []
    for k in range(n):
        if k:
            wf = w.step()
        out.append({o.robot: frame_msg(o, ts=time.time()) for o in wf.observations})
    return out


def reference_round(rps: dict, obs: dict, f: int, out: dict) -> None:
    """One frame of the in-process evaluation: every robot embeds, votes on every human anyone
    embedded with every peer embedding delivered, and holds the consensus of all votes; into
    ``out[robot, frame, human]``."""
    embs = {r: rps[r].embed(obs[r]) for r in ROBOTS}
    humans = sorted(set().union(*[set(e) for e in embs.values()]))
    votes = {}
    for r in ROBOTS:
        for h in humans:
            others = {j: embs[j][h].emb for j in ROBOTS if j != r and h in embs[j]}
            v = rps[r].decide(f, h, others)
            if v is not None:
                votes[r, h] = v
    for r in ROBOTS:
        for h in humans:
            ballots = [votes[j, h] for j in ROBOTS if (j, h) in votes]
            if ballots:
                own = votes.get((r, h))
                out[r, f, h] = {"pred": consensus(ballots).pred,
                                "vote": None if own is None else own.pred,
                                "mode": None if own is None else own.mode,
                                "conf": None if own is None else own.conf,
                                "n": len(ballots)}


def _reference(bank: str, frames: list[dict]) -> dict:
    """The in-process evaluation: the RobotPerception loop with every message delivered."""
    from peer.perception import RuntimePerception

    rps = {r: RuntimePerception(r, bank) for r in ROBOTS}
    out: dict = {}
    for f, fr in enumerate(frames):
        obs = {r: observation_from_msg(decode_frame(encode(fr[r]))) for r in ROBOTS}
        reference_round(rps, obs, f, out)
    return out


def test_no_loss_predictions_equal_the_in_process_evaluation(swarm):
    frames = _world_frames(40)
    ref = _reference(swarm.bank, frames)
    assert ref, "the episode has no decision at all"
    t0 = time.time()
    # 5 Hz: each round may take its full 90 + 90 ms without overlapping the next frame.
    pub = FramePublisher(swarm.session, frames, rate_hz=5.0).start()
    pub.join(30)
    assert pub.sent == len(frames)
    want = {r: {(f, h) for (rr, f, h) in ref if rr == r} for r in ROBOTS}
    for r in ROBOTS:
        swarm.procs[r].wait_for(
            lambda ev, r=r: want[r] <= {(e["frame"], e["human"]) for e in ev
                                        if e["event"] == "decision" and e["_rx"] >= t0}, 10)
    for r in ROBOTS:
        got = {(e["frame"], e["human"]): e for e in decisions(swarm.procs[r], t0)}
        for (f, h) in sorted(want[r]):
            exp, e = ref[r, f, h], got[f, h]
            assert (e["pred"], e["vote"], e["mode"], e["n"]) == (
                exp["pred"], exp["vote"], exp["mode"], exp["n"]), (
                r, f, h, {k: v for k, v in e.items() if k not in ("t", "robot", "event")}, exp)
            if exp["conf"] is not None:
                assert e["conf"] == pytest.approx(exp["conf"], abs=1e-3)
        assert set(got) == want[r]


def _synthetic(n: int, seen=ROBOTS) -> list[dict]:
    return [{r: synth_frame(r, k, [1] if r in seen else []) for r in ROBOTS} for k in range(n)]


def _raw(msg) -> dict:
    return msgpack.unpackb(encode(msg), raw=False)


def test_bad_payloads_are_counted_and_deciding_goes_on(swarm):
    s = swarm.session
    before = fetch_infos(s)
    token = s.liveliness().declare_token("swarm/default/alive/r7")  # a live liar
    try:
        poll_until(lambda: all("r7" in i["alive_peers"] for i in fetch_infos(s).values()), 5)
        pub = FramePublisher(s, _synthetic(50)).start()
        poll_until(lambda: pub.sent >= 25, 10)
        k = pub.sent
        k7 = embedding_key("default", "r7", 1)
        bad = []
        bad.append((k7, b"\xc1\xc1 not msgpack"))
        m = _raw(emb_msg("r7", k, 1))
        m["emb"] = np.full(128, np.nan, np.float32).tobytes()
        bad.append((k7, msgpack.packb(m)))
        m = _raw(emb_msg("r7", k, 1))
        m["emb"] = np.zeros(64, np.float32).tobytes()
        bad.append((k7, msgpack.packb(m)))
        m = _raw(emb_msg("r7", k, 1))
        m["v"] = SCHEMA_VERSION - 1  # an older schema
        bad.append((k7, msgpack.packb(m)))
        bad.append((k7, encode(emb_msg("r2", k, 1))))  # r2's name on r7's key
        bad.append((embedding_key("default", "r9", 1), encode(emb_msg("r9", k, 1))))  # no token
        bad.append((k7, encode(emb_msg("r7", 0, 1))))  # far behind the current frame
        replayed = encode(vote_msg("r7", k + 3, 1))
        bad += [(vote_key("default", "r7", 1), replayed)] * 2
        bad.append(("swarm/default/robot/r7/embedding/x1", b"\x80"))  # outside the contract
        bad.append((frame_key("default", "r1"), b"\x93\x01\x02\x03"))  # r1's frame: no map
        for key, payload in bad:
            s.put(key, payload)
        pub.join(10)
        want = {"undecodable": 1, "nonfinite": 1, "size": 1, "version": 1, "mismatch": 1,
                "unknown_robot": 1, "replay": 1, "key": 1}

        def counted():
            infos = fetch_infos(s)
            if sorted(infos) != ROBOTS:
                return None
            for r, i in infos.items():
                by, was = i["rejected_by_reason"], before[r]["rejected_by_reason"]
                d = {x: by.get(x, 0) - was.get(x, 0) for x in by}
                if any(d.get(x, 0) < n for x, n in want.items()) or d.get("stale", 0) < 1:
                    return None
                # (info is a snapshot, up to 0.5 s old: wait for the last frames too)
                if i["frames"] - before[r]["frames"] < 45:
                    return None
            return infos

        infos = poll_until(counted, 10, every=0.3)
    finally:
        token.undeclare()
    for r, i in infos.items():
        was = before[r]["rejected_by_reason"]
        by = i["rejected_by_reason"]
        for x, n in want.items():
            assert by.get(x, 0) - was.get(x, 0) == n, (r, x, by)
        assert i["errors"] == 0, (r, i)
        assert i["frames"] - before[r]["frames"] >= 45, (r, i["frames"])
    assert infos["r1"]["rejected_by_reason"]["schema"] >= 1  # the broken frame


def test_watch_once_shows_the_fleet(swarm):
    import subprocess

    from .procs import PY, ROOT, child_env

    pub = FramePublisher(swarm.session, _synthetic(30)).start()
    try:
        out = subprocess.run(
            [PY, "-m", "swarm_cli.main", "watch", "--once", "--interval", "1.5",
             "--no-multicast-scouting", "--connect", swarm.hub, "--listen", endpoint(0)],
            capture_output=True, text=True, timeout=30, env=child_env(), cwd=str(ROOT))
    finally:
        pub.stop.set()
        pub.join(5)
    assert out.returncode == 0, out.stderr[-2000:]
    text = out.stdout
    assert "robots alive: r1, r2, r3, r4" in text, text
    assert "human 1:" in text and "collective-4" in text, text


def _decisions_on_frames_after(proc: Child, pub: FramePublisher, t: float) -> list[dict]:
    """This robot's decisions on frames ``pub`` published after ``t``: by frame, not by when
    the decision was logged, which a loaded machine may do late."""
    return [e for e in proc.kind("decision") if pub.ours(e, sent_after=t)]


def test_killed_peer_makes_the_others_fall_back_and_rejoins(swarm):
    s = swarm.session
    # Every robot sees human 1; 30 s of frames, stopped at the end: a restart on a slow host
    # must not outlast them.
    pub = FramePublisher(s, _synthetic(300)).start()
    try:
        for r in ROBOTS:
            swarm.procs[r].wait_for(lambda ev: any(
                e["event"] == "decision" and pub.ours(e) and e["mode"] == "collective-4"
                for e in ev), 10)
        victim = swarm.procs["r4"]
        t_kill = time.time()
        victim.signal(signal.SIGKILL)
        victim.p.wait(5)
        # Within a few seconds r4 leaves everyone's membership (link closed / lease expired).
        poll_until(lambda: all(fetch_infos(s, robot=r).get(r, {}).get("alive_peers") ==
                               [x for x in ROBOTS[:3] if x != r] for r in ROBOTS[:3]), 5,
                   every=0.2)
        assert time.time() - t_kill < 5
        # No collective-4 on the frames published from 1.5 s after the kill on: the
        # survivors fell back.
        t_check = t_kill + 1.5
        for r in ROBOTS[:3]:
            swarm.procs[r].wait_for(lambda ev: any(
                e["event"] == "decision" and pub.ours(e, sent_after=t_check + 1) for e in ev), 10)
            after = [e for e in _decisions_on_frames_after(swarm.procs[r], pub, t_check)
                     if e["seen"]]
            modes = {e["mode"] for e in after}
            assert modes and "collective-4" not in modes, (
                r, [(e["frame"], e["mode"], e["voters"]) for e in after])
            assert "collective-3" in modes, (r, modes)
        assert swarm.procs["r1"].p.poll() is None  # nobody else died
        # Restart r4: back to collective-4.
        swarm.start("r4").wait_for(lambda ev: any(e["event"] == "start" for e in ev), 60)
        t_back = time.time()
        for r in ROBOTS:
            swarm.procs[r].wait_for(lambda ev: any(
                e["event"] == "decision" and e["mode"] == "collective-4"
                and pub.ours(e, sent_after=t_back) for e in ev), 10)
    finally:
        pub.stop.set()
        pub.join(5)
        if swarm.procs["r4"].p.poll() is not None:  # failed before the restart: the tests
            swarm.start("r4").wait_for(                # after this one want four robots
                lambda ev: any(e["event"] == "start" for e in ev), 60)


def test_sigint_exits_zero_and_the_token_goes(swarm):
    p = swarm.procs["r3"]
    t = time.monotonic()
    p.signal(signal.SIGINT)
    rc = p.p.wait(5)
    took = time.monotonic() - t
    assert rc == 0 and took < 2.0, (rc, took, p.stderr_tail())
    assert p.kind("summary")[-1]["final"] is True
    assert alive_robots(swarm.session) == ["r1", "r2", "r4"]
    poll_until(lambda: fetch_infos(swarm.session, robot="r1").get("r1", {}).get(
        "alive_peers") == ["r2", "r4"], 3)
