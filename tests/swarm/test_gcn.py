import numpy as np
import torch

from swarm.graph import build_graphs, collate
from swarm.nn.adjacency import dense_normalized_adjacency, normalized_adjacency
from swarm.nn.gcn import GCN, GCNLayer, GNNHead
from swarm.nn.numpy_forward import NumpyGCN
from tests.swarm.synth import make_episode


def test_layer_on_a_hand_computed_star():
    # Centre 0 joined to 1 (weight 0.5) and 2 (weight 1.0). With self-loops the degrees are
    # 2.5, 1.5, 2.0, so e.g. Â01 = 0.5 / sqrt(2.5 * 1.5) = 0.258199.
    ei = torch.tensor([[0, 1, 0, 2], [1, 0, 2, 0]])
    ew = torch.tensor([0.5, 0.5, 1.0, 1.0])
    adj = normalized_adjacency(ei, ew, 3)
    expected_adj = torch.tensor([[0.4, 0.258199, 0.447214],
                                 [0.258199, 0.666667, 0.0],
                                 [0.447214, 0.0, 0.5]])
    torch.testing.assert_close(adj.to_dense(), expected_adj, atol=1e-6, rtol=0)
    layer = GCNLayer(2, 2)
    with torch.no_grad():
        layer.weight.copy_(torch.tensor([[1.0, -1.0], [2.0, 0.5]]))
    h = torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    out = layer(h, adj)
    expected = torch.tensor([[2.258039, 0.0], [1.591532, 0.075134], [1.947214, 0.0]])
    torch.testing.assert_close(out, expected, atol=1e-5, rtol=0)
    dense = torch.tensor([[0.0, 0.5, 1.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]])
    torch.testing.assert_close(layer(h, dense_normalized_adjacency(dense)), expected, atol=1e-5,
                               rtol=0)


def test_batch_equals_one_by_one():
    torch.manual_seed(0)
    ep = make_episode(seed=1, robots=3, frames=30, humans=2)
    graphs = []
    for r in range(3):
        for f in range(0, 30, 3):
            graphs += list(build_graphs(ep.observation(r, f)).values())
    sizes = {g.num_nodes for g in graphs}
    assert len(sizes) > 1, "need graphs of different sizes"
    gcn = GCN(63, 32, 128).eval()
    head = GNNHead()
    with torch.no_grad():
        batched = gcn(collate(graphs))
        single = torch.cat([gcn(collate([g])) for g in graphs])
        assert batched.shape == (len(graphs), 128)
        torch.testing.assert_close(batched, single, atol=1e-5, rtol=1e-5)
        # The robot's per-frame path (NumPy) computes the same embeddings and logits.
        emb, logits = NumpyGCN(gcn, head)(graphs)
        np.testing.assert_allclose(emb, batched.numpy(), atol=1e-5, rtol=1e-5)
        np.testing.assert_allclose(logits, head(batched).numpy(), atol=1e-5, rtol=1e-5)
        assert head(batched).shape == (len(graphs), 4)


def test_reset_parameters_is_seeded():
    torch.manual_seed(3)
    a = GCN(5, 4, 6)
    torch.manual_seed(3)
    b = GCN(5, 4, 6)
    for p, q in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(p, q)
    a.reset_parameters()
    assert not np.allclose(a.conv1.weight.detach(), b.conv1.weight.detach())


def test_numpy_gcn_with_bias_matches_torch():
    ep = make_episode(seed=4)
    graphs = [g for f in range(0, 20, 4) for g in build_graphs(ep.observation(0, f)).values()]
    torch.manual_seed(5)
    gcn, head = GCN(63, 16, 8, bias=True).eval(), GNNHead(8)
    with torch.no_grad():
        for layer in (gcn.conv1, gcn.conv2):
            layer.bias.uniform_(-0.5, 0.5)
        ref = gcn(collate(graphs))
        emb, logits = NumpyGCN(gcn, head)(graphs)
        np.testing.assert_allclose(emb, ref.numpy(), atol=1e-5, rtol=1e-5)
        np.testing.assert_allclose(logits, head(ref).numpy(), atol=1e-5, rtol=1e-5)
