"""TG-GAT (Eq. 11-15): temporal bias, edge threshold, attention normalisation, GATConv oracle."""

from __future__ import annotations

import math

import pytest
import torch

from drlth.models.graph import cosine_adjacency
from drlth.models.tggat import TGGAT, temporal_bias


def seeded_layer(seed: int, **kw) -> TGGAT:
    torch.manual_seed(seed)  # parameter init only; every test seeds its own layer
    return TGGAT(**kw)


def test_temporal_bias_hand_values():
    b = temporal_bias(6, beta=0.3, lam=0.5)
    assert b.shape == (6, 6)
    assert b[0, 0].item() == pytest.approx(0.3)
    assert b[2, 3].item() == pytest.approx(0.3 * math.exp(-0.5))  # 0.18196
    assert b[5, 0].item() == pytest.approx(0.3 * math.exp(-2.5))  # 0.02463
    assert torch.equal(b, b.T)


def test_edge_threshold_is_strict_and_symmetric_with_self_loops():
    # unit vectors with known cosines to node 0: cos 0.81 (edge), 0.8 (no edge, strict), 0.79
    def unit(c):
        return torch.tensor([c, math.sqrt(1 - c * c), 0.0, 0.0])

    x = torch.stack([unit(1.0), unit(0.81), unit(0.79), torch.zeros(4)])[None]  # [1, 4, 4]
    adj = cosine_adjacency(x, 0.8)[0]
    assert adj.diagonal().all()  # self-loops, also for the zero vector
    assert adj[0, 1] and adj[1, 0]
    assert not adj[0, 2] and not adj[2, 0]
    assert not adj[3, :3].any()  # a zero vector has no neighbours but itself
    exact = torch.tensor([[1.0, 0.0], [0.8, 0.6]])[None]  # cosine exactly tau in float32
    assert (exact[0, 0] @ exact[0, 1]) == torch.tensor(0.8)
    assert not cosine_adjacency(exact, 0.8)[0, 0, 1]


def test_attention_sums_to_one_over_neighbourhood_and_zero_outside(gen):
    layer = seeded_layer(0)
    x = torch.randn(4, 6, 256, generator=gen)
    x[:, 3] = x[:, 2] + 0.1 * torch.randn(4, 256, generator=gen)  # guarantee an edge 2-3
    h, adj, att = layer(x)
    assert h.shape == (4, 6, 256) and att.shape == (4, 2, 6, 6)
    torch.testing.assert_close(att.sum(-1), torch.ones(4, 2, 6))
    assert (att[~adj.unsqueeze(1).expand_as(att)] == 0).all()
    assert adj[:, 2, 3].all() and (att[:, :, 2, 3] > 0).all()
    assert (h >= 0).all()  # ReLU of Eq. 15


def reference_tggat(layer: TGGAT, x: torch.Tensor, adj: torch.Tensor) -> torch.Tensor:
    """Eq. 12-15 node by node, head by head, with Python loops (slow and obvious)."""
    b, n, _ = x.shape
    out = torch.zeros(b, n, layer.heads * layer.head_dim)
    w = layer.lin.weight.view(layer.heads, layer.head_dim, -1)
    for s in range(b):
        for k in range(layer.heads):
            z = x[s] @ w[k].T  # [N, C]
            a = torch.cat([layer.att_dst[k], layer.att_src[k]])
            for i in range(n):
                nbrs = [j for j in range(n) if adj[s, i, j]]
                e = torch.stack(
                    [
                        torch.nn.functional.leaky_relu(a @ torch.cat([z[i], z[j]]), 0.2)
                        + layer.beta * math.exp(-layer.lam * abs(i - j))
                        for j in nbrs
                    ]
                )
                alpha = torch.softmax(e, 0)
                agg = sum(alpha[m] * z[j] for m, j in enumerate(nbrs))
                out[s, i, k * layer.head_dim : (k + 1) * layer.head_dim] = torch.relu(agg)
    return out


def test_matches_loop_reference_with_temporal_bias(gen):
    layer = seeded_layer(1)
    base = torch.randn(2, 1, 256, generator=gen)
    scale = torch.tensor([0.2, 0.3, 0.9, 0.4, 1.2, 0.25]).view(1, 6, 1)
    x = base + scale * torch.randn(2, 6, 256, generator=gen)  # some pairs above tau, some not
    with torch.no_grad():
        h, adj, _ = layer(x)
        ref = reference_tggat(layer, x, adj)
    off = adj.sum() - 2 * 6
    assert 0 < off < 2 * 30  # a graph that is neither empty nor complete
    torch.testing.assert_close(h, ref, atol=1e-5, rtol=1e-5)


def test_temporal_bias_changes_the_attention(gen):
    x = torch.randn(1, 1, 256, generator=gen) + 0.1 * torch.randn(1, 6, 256, generator=gen)
    with_bias, no_bias = seeded_layer(2), seeded_layer(2, beta=0.0)
    _, adj, att_b = with_bias(x)
    _, _, att_0 = no_bias(x)
    assert adj.all()  # complete graph: all frames near-identical
    # softmax(e + bias) == softmax(e) * exp(bias), renormalised: check that identity
    bias = temporal_bias(6)
    expect = att_0 * bias.exp()
    expect = expect / expect.sum(-1, keepdim=True)
    torch.testing.assert_close(att_b, expect, atol=1e-6, rtol=1e-5)
    assert not torch.allclose(att_b, att_0, atol=1e-3)


def test_beta_zero_equals_pyg_gatconv(gen):
    from torch_geometric.nn import GATConv

    layer = seeded_layer(3, beta=0.0)
    conv = GATConv(256, 128, heads=2, concat=True, bias=False, add_self_loops=True)
    with torch.no_grad():
        conv.lin.weight.copy_(layer.lin.weight)
        conv.att_src.copy_(layer.att_src.unsqueeze(0))
        conv.att_dst.copy_(layer.att_dst.unsqueeze(0))
    b = 5
    base = torch.randn(b, 1, 256, generator=gen)
    scale = torch.tensor([0.2, 0.3, 0.9, 0.4, 1.2, 0.25]).view(1, 6, 1)
    x = base + scale * torch.randn(b, 6, 256, generator=gen)
    with torch.no_grad():
        h, adj, _ = layer(x)
        # the same graphs as one disjoint PyG graph; PyG adds the self-loops itself
        off = adj & ~torch.eye(6, dtype=torch.bool)
        s, i, j = off.nonzero(as_tuple=True)
        edge_index = torch.stack([s * 6 + j, s * 6 + i])  # message j -> i
        ref = torch.relu(conv(x.reshape(b * 6, 256), edge_index)).view(b, 6, 256)
    assert edge_index.shape[1] > 0
    torch.testing.assert_close(h, ref, atol=1e-5, rtol=1e-5)
