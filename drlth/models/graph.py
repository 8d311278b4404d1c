"""Dense graph utilities over the T frame nodes: cosine edges (Eq. 11) and a dense GCN layer.

A graph of 6 nodes is tiny, so every graph here is a dense adjacency tensor [B, N, N] and
all layers are batched matrix products; no scatter operations.
"""

from __future__ import annotations

import torch
from torch import nn


def cosine_adjacency(x: torch.Tensor, threshold: float = 0.8) -> torch.Tensor:
    r"""Undirected frame graph of Eq. 11, with self-loops.

    .. math::
        \cos(x_i, x_j) = \frac{x_i \cdot x_j}{\|x_i\| \|x_j\|}, \qquad
        (i, j) \in \mathcal{E} \iff \cos(x_i, x_j) > \tau \ \text{or}\ i = j

    A zero vector has cosine 0 with everything (norms are clamped at 1e-8), so it keeps only
    its self-loop. The edge test is a threshold, hence not differentiable: the result is a
    constant of the graph.

    Shapes: x [B, N, F] -> adjacency bool [B, N, N], symmetric, diagonal True.
    """
    with torch.no_grad():
        xn = x / x.norm(dim=-1, keepdim=True).clamp_min(1e-8)  # [B, N, F]
        cos = xn @ xn.transpose(1, 2)  # [B, N, N]
        adj = cos > threshold
        adj = adj | adj.transpose(1, 2)  # undirected even if rounding breaks the symmetry
        idx = torch.arange(x.shape[1], device=x.device)
        return adj | (idx.unsqueeze(0) == idx.unsqueeze(1))  # self-loops


def gcn_normalize(adj: torch.Tensor) -> torch.Tensor:
    r"""Symmetric normalisation :math:`D^{-1/2} A D^{-1/2}` of a weighted adjacency [B, N, N].

    ``adj`` must already hold its self-loops (all graphs here do); degrees are clamped at 1e-6.
    """
    deg = adj.sum(-1).clamp_min(1e-6).rsqrt()  # [B, N]
    return deg.unsqueeze(-1) * adj * deg.unsqueeze(-2)


class DenseGCN(nn.Module):
    r"""One dense graph-convolution layer, :math:`\hat A X W + b` with
    :math:`\hat A = D^{-1/2} A D^{-1/2}` (Kipf and Welling), optionally followed by ReLU.

    Used as the pooling GNNs of GHAM (Eq. 16, 19; no activation, the softmax follows) and as
    the plain GNN that replaces TG-GAT in the DRL-H ablation (with ReLU).

    Shapes: x [B, N, F_in], adj [B, N, N] (bool or float, with self-loops) -> [B, N, F_out].
    """

    def __init__(self, in_dim: int, out_dim: int, activation: bool = False) -> None:
        super().__init__()
        self.lin = nn.Linear(in_dim, out_dim)
        self.activation = activation

    def forward(self, x: torch.Tensor, adj: torch.Tensor) -> torch.Tensor:
        """:param x: [B, N, F_in]. :param adj: [B, N, N]. :returns: [B, N, F_out]."""
        a_hat = gcn_normalize(adj.to(x.dtype))
        out = a_hat @ self.lin(x)  # [B, N, F_out]
        return torch.relu(out) if self.activation else out


class PlainGNN(nn.Module):
    """The DRL-H temporal stage: a ReLU dense GCN over the cosine frame graph (no attention,
    no temporal bias). Same interface as :class:`drlth.models.tggat.TGGAT`.

    Shapes: x [B, T, F] -> (h [B, T, F], adjacency bool [B, T, T], attention None).
    """

    def __init__(self, feature_dim: int, threshold: float) -> None:
        super().__init__()
        self.gcn = DenseGCN(feature_dim, feature_dim, activation=True)
        self.threshold = threshold

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, None]:
        """:param x: [B, T, F] frame features, oldest first."""
        adj = cosine_adjacency(x, self.threshold)
        return self.gcn(x, adj), adj, None
