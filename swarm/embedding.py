"""Run the frozen GCN over every graph of an episode: embeddings and per-frame GNN logits."""

from __future__ import annotations

import numpy as np
import torch

from swarm.classes import NUM_ACTIONS
from swarm.data.tensors import EpisodeTensors
from swarm.graph import PackedGraphs
from swarm.nn.gcn import GCN, GNNHead


@torch.no_grad()
def embed_packed(gcn: GCN, head: GNNHead, graphs: PackedGraphs,
                 batch_graphs: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """(G, D) embeddings and (G, 4) logits of all packed graphs, in eval mode."""
    was = gcn.training, head.training
    gcn.eval()
    head.eval()
    embs, logits = [], []
    for a in range(0, graphs.num_graphs, batch_graphs):
        b = graphs.batch(np.arange(a, min(a + batch_graphs, graphs.num_graphs)))
        e = gcn(b)
        embs.append(e.numpy())
        logits.append(head(e).numpy())
    gcn.train(was[0])
    head.train(was[1])
    if not embs:
        return (np.zeros((0, gcn.out_dim), np.float32), np.zeros((0, NUM_ACTIONS), np.float32))
    return np.concatenate(embs), np.concatenate(logits)


def embed_episode(gcn: GCN, head: GNNHead, et: EpisodeTensors) -> tuple[np.ndarray, np.ndarray]:
    """-> emb (R, T, H, D) float32 and gnn logits (R, T, H, 4), zeros where unseen."""
    e, lg = embed_packed(gcn, head, et.graphs)
    R, T, H = et.shape
    emb = np.zeros((R, T, H, gcn.out_dim), np.float32)
    logits = np.zeros((R, T, H, NUM_ACTIONS), np.float32)
    m = et.seen
    emb[m] = e[et.graph_index[m]]
    logits[m] = lg[et.graph_index[m]]
    return emb, logits
