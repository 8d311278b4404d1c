"""TG-GAT: temporal-guided graph attention over the 6 frame nodes (paper Sec. III-C, Eq. 11-15)."""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

from drlth.models.graph import cosine_adjacency

#: Logit given to non-edges before the softmax; finite so that ONNX Runtime never sees inf - inf.
_NEG = -1.0e9


def temporal_bias(num_nodes: int, beta: float = 0.3, lam: float = 0.5) -> torch.Tensor:
    r"""The temporal term of Eq. 13, :math:`\beta e^{-\lambda |i - j|}`, as a [N, N] matrix."""
    idx = torch.arange(num_nodes, dtype=torch.float32)
    return beta * torch.exp(-lam * (idx[:, None] - idx[None, :]).abs())


class TGGAT(nn.Module):
    r"""Temporal-guided graph attention layer, dense and batched (Eq. 11-15).

    Nodes are the T frame features :math:`x_i` of one modality (oldest first, node T-1 = t).

    .. math::
        \text{(11)}\ \ (i, j) \in \mathcal{E} \iff \cos(x_i, x_j) > \tau\ \text{or}\ i = j
        \qquad \text{(12)}\ \ z_i^{(k)} = W^{(k)} x_i,\ W^{(k)} \in \mathbb{R}^{128 \times 256}

        \text{(13)}\ \ e_{ij}^{(k)} = \mathrm{LeakyReLU}\big(a^{(k)T} [z_i^{(k)} \| z_j^{(k)}]\big)
            + \beta e^{-\lambda |i - j|}

        \text{(14)}\ \ \alpha_{ij}^{(k)} = \frac{\exp e_{ij}^{(k)}}
            {\sum_{m \in \mathcal{N}(i)} \exp e_{im}^{(k)}}
        \qquad \text{(15)}\ \ h_i = \big\Vert_{k=1}^{H}
            \mathrm{ReLU}\Big(\sum_{j \in \mathcal{N}(i)} \alpha_{ij}^{(k)} z_j^{(k)}\Big)

    with :math:`\mathcal{N}(i)` the graph neighbourhood of i including i itself. With
    :math:`\beta = 0` this is PyTorch Geometric's ``GATConv`` (concatenated heads, no bias)
    followed by ReLU; the test suite checks exactly that. The attention vector is split as
    ``a = [att_dst; att_src]``: ``att_dst`` multiplies the receiving node z_i.

    Shapes: x [B, T, F_in] -> h [B, T, H * C], adjacency bool [B, T, T],
    attention [B, H, T, T] (row i holds alpha_i., summing to 1).
    """

    def __init__(
        self,
        in_dim: int = 256,
        heads: int = 2,
        head_dim: int = 128,
        threshold: float = 0.8,
        beta: float = 0.3,
        lam: float = 0.5,
        negative_slope: float = 0.2,
        num_nodes: int = 6,
    ) -> None:
        super().__init__()
        self.heads, self.head_dim = heads, head_dim
        self.threshold, self.beta, self.lam = threshold, beta, lam
        self.negative_slope = negative_slope
        self.lin = nn.Linear(in_dim, heads * head_dim, bias=False)  # W of Eq. 12, per head
        self.att_dst = nn.Parameter(torch.empty(heads, head_dim))  # first half of a (z_i)
        self.att_src = nn.Parameter(torch.empty(heads, head_dim))  # second half of a (z_j)
        self.register_buffer("time_bias", temporal_bias(num_nodes, beta, lam), persistent=False)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Glorot initialisation, as in GAT."""
        nn.init.xavier_uniform_(self.lin.weight)
        bound = math.sqrt(6.0 / (self.head_dim + 1))
        nn.init.uniform_(self.att_dst, -bound, bound)
        nn.init.uniform_(self.att_src, -bound, bound)

    def _bias(self, n: int, like: torch.Tensor) -> torch.Tensor:
        if n == self.time_bias.shape[0]:
            return self.time_bias
        return temporal_bias(n, self.beta, self.lam).to(like)

    def node_terms(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The per-node part of Eq. 12-13: z = W x and the two halves of a^T [z_i || z_j].

        It depends on one frame only, so the frame-aware update computes it once per distinct
        frame (:meth:`forward_indexed`).

        :param x: [..., F_in]. :returns: (z [..., H, C], s_dst [..., H], s_src [..., H]).
        """
        z = self.lin(x).unflatten(-1, (self.heads, self.head_dim))
        return z, (z * self.att_dst).sum(-1), (z * self.att_src).sum(-1)

    def attend(
        self, z: torch.Tensor, s_dst: torch.Tensor, s_src: torch.Tensor, adj: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Eq. 13-15 from the node terms of the T nodes of each window.

        :param z: [B, T, H, C]; ``s_dst``, ``s_src`` [B, T, H]; ``adj`` bool [B, T, T].
        :returns: (h [B, T, H*C], adj, attention [B, H, T, T]).
        """
        n = z.shape[1]
        e = F.leaky_relu(
            s_dst.transpose(1, 2).unsqueeze(-1) + s_src.transpose(1, 2).unsqueeze(-2),
            self.negative_slope,
        )
        e = e + self._bias(n, e)  # [B, H, T, T], Eq. 13
        e = e.masked_fill(~adj.unsqueeze(1), _NEG)
        attn = torch.softmax(e, dim=-1)  # Eq. 14, [B, H, T, T]
        out = attn @ z.transpose(1, 2)  # [B, H, T, C]
        h = torch.relu(out.transpose(1, 2).flatten(2))  # Eq. 15, [B, T, H*C]
        return h, adj, attn

    def forward(
        self, x: torch.Tensor, adj: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """:param x: [B, T, F_in] frame features. :param adj: optional bool [B, T, T] graph
        (with self-loops); computed from Eq. 11 when omitted.
        :returns: (h [B, T, H*C], adj [B, T, T], attention [B, H, T, T])."""
        if adj is None:
            adj = cosine_adjacency(x, self.threshold)
        return self.attend(*self.node_terms(x), adj)

    def forward_indexed(
        self, x: torch.Tensor, window: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Same result as ``forward(x[window])``, with the node terms computed once per frame.

        :param x: [N, F_in] distinct frame features. :param window: int64 [B, T] rows of ``x``
            forming each window, oldest first.
        """
        adj = cosine_adjacency(x[window], self.threshold)
        z, s_dst, s_src = self.node_terms(x)
        return self.attend(z[window], s_dst[window], s_src[window], adj)
