"""Networked peers that track and name the workers themselves compute what the in-process
evaluation computes: with every message delivered, the same fleet ids and the same decisions
(three workers, anonymous frames with pose noise)."""

from __future__ import annotations

import contextlib
import json
import time

import pytest

from codec import decode_frame, encode
from peer.frames import observation_from_msg
from peer.worker_ids import WorkerIds
from sim_bridge.bridge import frame_msg

from .procs import FramePublisher
from .test_processes import ROBOTS, Swarm, reference_round, start_swarm

pytestmark = pytest.mark.timeout(180)

# Every message has to make its round for the comparison to hold: generous waits at a slow
# frame clock, so that a scheduling hiccup of the host is not read as a different decision
# (with 90 ms at 5 Hz a full-suite run once saw one vote differ, with 150 ms at 3 Hz a
# fresh-clone run once). Both phases together stay under the 500 ms between frames at 2 Hz:
# a newer frame would end the round.
TRACK_FLAGS = ["--deadline-ms", "200", "--vote-deadline-ms", "240", "--grace-ms", "200",
               "--identity", "track"]
RATE_HZ = 2.0


@pytest.fixture(scope="module")
def tracking_swarm(bank_path, log_dir):
    sw = Swarm(bank_path, log_dir / "tracking", TRACK_FLAGS)
    (log_dir / "tracking").mkdir(exist_ok=True)
    try:
        yield start_swarm(sw)
    finally:
        sw.close()


def _frames(n: int, seed: int = 4) -> tuple[list[dict], list]:
    from sim_bridge.world import World

    w = World(scenario=3, num_robots=4, num_humans=3)  # anonymous ids, default pose noise
    wf = w.reset(seed=seed)
    out, truth = [], []
    for k in range(n):
        if k:
            wf = w.step()
        out.append({o.robot: frame_msg(o, ts=time.time()) for o in wf.observations})
        truth.append(wf.det_truth)
    return out, truth


def _reference(bank: str, frames: list[dict]) -> dict:
    """What the peers compute, in process: identity, embeddings, votes, consensus, with every
    robot's seen of frame k reaching every other robot before frame k + 1."""
    from peer.perception import RuntimePerception

    rps = {r: RuntimePerception(r, bank) for r in ROBOTS}
    ids = {r: WorkerIds(r, "track") for r in ROBOTS}
    out: dict = {}
    for f, fr in enumerate(frames):
        obs, seen = {}, []
        for r in ROBOTS:
            own = ids[r].own_frame(observation_from_msg(decode_frame(encode(fr[r]))), 0.0)
            rps[r].rename(own.renames)
            obs[r] = own.obs
            seen.append(own.seen)
        for r in ROBOTS:
            for m in seen:
                if m.robot != r:
                    ids[r].receive(m)
        reference_round(rps, obs, f, out)
    return out


def test_tracking_peers_name_and_decide_as_the_in_process_evaluation(tracking_swarm):
    sw = tracking_swarm
    frames, _ = _frames(40)
    ref = _reference(sw.bank, frames)
    humans = {h for (_, _, h) in ref}
    assert len(humans) >= 2, "the episode shows fewer than two workers"
    t0 = time.time()
    pub = FramePublisher(sw.session, frames, rate_hz=RATE_HZ).start()
    pub.join(len(frames) / RATE_HZ + 15)
    assert pub.sent == len(frames)
    want = {r: {(f, h) for (rr, f, h) in ref if rr == r} for r in ROBOTS}
    for r in ROBOTS:
        with contextlib.suppress(TimeoutError):  # the comparison below says what differs
            sw.procs[r].wait_for(
                lambda ev, r=r: want[r] <= {(e["frame"], e["human"]) for e in ev
                                            if e["event"] == "decision" and e["_rx"] >= t0},
                15)
    for r in ROBOTS:
        got = {(e["frame"], e["human"]): e for e in sw.procs[r].kind("decision")
               if e["_rx"] >= t0}
        # The same fleet ids, frame by frame.
        assert set(got) == want[r], (r, "missing", sorted(want[r] - set(got)), "extra",
                                     sorted(set(got) - want[r]))
        for (f, h) in sorted(want[r]):
            exp, e = ref[r, f, h], got[f, h]
            assert (e["pred"], e["vote"], e["mode"], e["n"]) == (
                exp["pred"], exp["vote"], exp["mode"], exp["n"]), json.dumps(
                    {"robot": r, "frame": f, "human": h, "peer": e, "in_process": exp},
                    default=str)
