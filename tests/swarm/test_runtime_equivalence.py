import numpy as np
import pytest

from swarm.consensus import consensus
from swarm.evaluate import predict_episode
from swarm.runtime import RobotPerception


def test_online_loop_equals_vectorised_evaluator(tiny_bank, episodes):
    ep = episodes["test"][0]
    p = predict_episode(tiny_bank, ep)
    robots = ep.robots
    perc = {r: RobotPerception(tiny_bank, r) for r in robots}
    n_checked = 0
    for f, frame_obs in enumerate(ep.observations()):
        hf = {obs.robot: perc[obs.robot].embed(obs) for obs in frame_obs}
        for hi, h in enumerate(ep.humans):
            votes = []
            for ri, r in enumerate(robots):
                peers = {q: hf[q][h].embedding for q in robots if q != r and h in hf[q]}
                vote = perc[r].decide(h, f, peers)
                assert (vote is not None) == bool(p.seen[ri, f, hi])
                if vote is None:
                    continue
                assert hf[r][h].gnn_pred == p.gnn[ri, f, hi]
                assert vote.pred == p.vote[ri, f, hi]
                assert vote.conf == pytest.approx(float(p.conf[ri, f, hi]), abs=1e-5)
                n = p.n_robots[ri, f, hi]
                model = p.ego if n == 1 else p.collective
                assert vote.mode == ("ego" if n == 1 else f"collective-{min(n, 3)}")
                np.testing.assert_array_equal(vote.forecast, model[ri, f, hi, 1:])
                votes.append(vote)
                n_checked += 1
            if votes:
                assert consensus(votes).pred == p.consensus[f, hi]
    assert n_checked > 50


def test_robot_id_is_checked(tiny_bank, episodes):
    obs = episodes["test"][0].observation(0, 0)
    with pytest.raises(ValueError):
        RobotPerception(tiny_bank, "r9").embed(obs)


def test_best_rule_keeps_the_n_max_minus_1_best_peers(tiny_bank, episodes):
    """More peers than the largest model takes: "best" averages the n_max - 1 with the highest
    visibility x confidence, exactly as if only those had delivered; "all" averages them all."""
    ep = episodes["test"][0]
    cap = tiny_bank.config.n_max - 1  # 2
    rng = np.random.default_rng(0)
    checked = 0
    for f, frame_obs in enumerate(ep.observations()):
        obs = frame_obs[0]
        h = ep.humans[0]
        best, only, every = (RobotPerception(tiny_bank, obs.robot, rule)
                             for rule in ("best", "all", "all"))
        for p in (best, only, every):
            if not p.embed(obs):
                break
        else:
            peers = {f"p{i}": rng.normal(size=128).astype(np.float32) for i in range(4)}
            scores = {"p0": 0.1, "p1": 0.9, "p2": 0.5, "p3": 0.2}
            top = {k: peers[k] for k in ("p1", "p2")}
            vb, vo = best.decide(h, f, peers, scores), only.decide(h, f, top)
            va = every.decide(h, f, peers)
            if vb is None:
                continue
            assert vb.mode == vo.mode == va.mode == f"collective-{cap + 1}"
            np.testing.assert_array_equal(vb.probs, vo.probs)
            assert not np.array_equal(vb.probs, va.probs)
            checked += 1
        if checked >= 3:
            break
    assert checked >= 3
    with pytest.raises(ValueError, match="peer_rule"):
        RobotPerception(tiny_bank, "r1", "median")


def test_renames_apply_at_once_so_an_exchange_moves_each_window(tiny_bank, episodes):
    """{A: B, B: A} from the fleet (two names exchanged): A's window carries on as B, and
    B's (here none) as A; one rename after the other would have put A's back on A."""
    ep = episodes["test"][0]
    r, h = ep.robots[0], ep.humans[0]
    other = h + 1000
    perc, ref = RobotPerception(tiny_bank, r), RobotPerception(tiny_bank, r)
    last = None
    for f, frame_obs in enumerate(ep.observations()):
        obs = next(o for o in frame_obs if o.robot == r)
        if h in perc.embed(obs) and h in ref.embed(obs):
            last = f
        if f >= 25 and last is not None:
            break
    assert last is not None
    before = ref.decide(h, last, {})
    assert before is not None
    perc.rename({h: other, other: h})
    moved = perc.decide(other, last, {})
    assert moved is not None and moved.pred == before.pred
    assert moved.conf == pytest.approx(before.conf)
    assert perc.decide(h, last, {}) is None
