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
