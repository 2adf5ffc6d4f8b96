import numpy as np
import pytest
import torch

from swarm.classes import NUM_CLASSES
from swarm.extractors import available_extractors, get_extractor, register_extractor
from swarm.features import SimpleNodeFeatures
from swarm.graph import EDGE_DECAY_M, PackedGraphs, build_graphs, collate
from tests.swarm.synth import make_episode


@pytest.fixture(scope="module")
def obs_two_humans():
    ep = make_episode(seed=3, robots=4, frames=40, humans=2)
    seen = ep.human_seen()
    for r in range(4):
        for f in range(40):
            if seen[r, f].all():
                return ep.observation(r, f)
    raise AssertionError("no frame with both humans")


def test_one_star_graph_per_human(obs_two_humans):
    obs = obs_two_humans
    graphs = build_graphs(obs)
    assert sorted(graphs) == obs.humans()
    n_obj = int(np.sum((obs.classes >= 1) & (obs.classes < NUM_CLASSES)))
    for h, g in graphs.items():
        assert g.human == h and g.center == 0 and g.robot == obs.robot and g.frame == obs.frame
        assert g.num_nodes == 1 + n_obj  # the other person is not part of the graph
        assert g.x.shape == (1 + n_obj, SimpleNodeFeatures.dim) and g.x.dtype == np.float32
        assert g.x[0, 0] == 1.0 and np.all(g.x[1:, 0] == 0.0)  # class one-hot of the human
        src, dst = g.edge_index
        assert np.all((src == 0) ^ (dst == 0))  # every edge touches the human
        np.testing.assert_allclose(g.edge_weight[:n_obj],
                                   np.exp(-g.distance_m[1:] / EDGE_DECAY_M), rtol=1e-6)
        np.testing.assert_allclose(g.x[0, NUM_CLASSES + 10:NUM_CLASSES + 13], 0.0)
        np.testing.assert_allclose(g.x[1:, NUM_CLASSES + 12] * 5.0, g.distance_m[1:], rtol=1e-5)
    a, b = graphs.values()
    assert not np.allclose(a.distance_m, b.distance_m)


def test_collate_equals_packed_batch(obs_two_humans):
    graphs = list(build_graphs(obs_two_humans).values())
    b1 = collate(graphs)
    b2 = PackedGraphs.from_graphs(graphs).batch([0, 1])
    assert torch.equal(b1.x, b2.x) and torch.equal(b1.center, b2.center)
    torch.testing.assert_close(b1.adj.to_dense(), b2.adj.to_dense())
    dense = b1.adj.to_dense()
    n0 = graphs[0].num_nodes
    assert torch.all(dense[:n0, n0:] == 0)  # block diagonal
    torch.testing.assert_close(dense, dense.T)


def test_extractor_registry():
    assert "simple" in available_extractors()
    assert get_extractor().dim == 63 and get_extractor("basic").dim == 27
    with pytest.raises(KeyError, match="known"):
        get_extractor("no-such-extractor")
    with pytest.raises(ValueError):
        register_extractor("simple", SimpleNodeFeatures)


def test_no_human_no_graph():
    ep = make_episode(seed=0, robots=1, frames=5, humans=1)
    obs = ep.observation(0, 0)
    keep = obs.classes != 0
    obs.classes, obs.boxes_px, obs.confs = obs.classes[keep], obs.boxes_px[keep], obs.confs[keep]
    obs.tracks, obs.colors = obs.tracks[keep], obs.colors[keep]
    assert build_graphs(obs) == {}


def test_simple_extends_basic(obs_two_humans):
    from swarm.features import KEYPOINTS, VIEW_RAY
    from swarm.keypoints import observation_keypoints

    obs = obs_two_humans
    simple = build_graphs(obs, get_extractor("simple"))
    basic = build_graphs(obs, get_extractor("basic"))
    for h, g in simple.items():
        np.testing.assert_array_equal(g.x[:, :27], basic[h].x)
        np.testing.assert_allclose(np.hypot(g.x[:, VIEW_RAY][:, 0], g.x[:, VIEW_RAY][:, 1]), 1.0,
                                   rtol=1e-5)
        np.testing.assert_array_equal(g.x[0, KEYPOINTS], observation_keypoints(obs, h))
        assert np.all(g.x[1:, KEYPOINTS] == 0)


def test_relational_hides_only_the_humans_world_position(obs_two_humans):
    from swarm.features import WORLD_XY

    obs = obs_two_humans
    simple = build_graphs(obs, get_extractor("simple"))
    rel = build_graphs(obs, get_extractor("relational"))
    for h, g in rel.items():
        s = simple[h].x
        assert np.all(g.x[0, WORLD_XY] == 0) and np.any(s[0, WORLD_XY] != 0)
        np.testing.assert_array_equal(np.delete(g.x, WORLD_XY, axis=1),
                                      np.delete(s, WORLD_XY, axis=1))
        np.testing.assert_array_equal(g.x[1:], s[1:])
