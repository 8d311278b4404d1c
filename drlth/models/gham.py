"""GHAM: graph hierarchical abstraction module for multi-modal fusion (paper Sec. III-D, Eq. 16-25).

Equation numbers follow the project's numbering (DESIGN.md, issue 4: TG-GAT is Eq. 11-15); the
LaTeX source in ``shared/paper`` numbers each equation one lower.
"""

from __future__ import annotations

import math
from typing import Literal

import torch
from torch import nn

from drlth.models.graph import DenseGCN


def diff_pool(
    x: torch.Tensor, adj: torch.Tensor, s: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    r"""Dense DiffPool coarsening with a given assignment (Eq. 17-18 and 20-21).

    .. math:: X' = S^T X, \qquad A' = S^T A S

    ``s`` holds assignment *probabilities* (already normalised). With ``s = softmax(logits)``
    this equals PyTorch Geometric's ``dense_diff_pool(x, adj, logits)[:2]`` (checked in the tests).

    Shapes: x [B, N, F], adj [B, N, N], s [B, N, K] -> (x' [B, K, F], adj' [B, K, K]).
    """
    st = s.transpose(1, 2)  # [B, K, N]
    return st @ x, st @ adj @ s


class GHAM(nn.Module):
    r"""Hierarchical pooling 6 -> 2 -> 1 node per modality, then weighted fusion at each scale.

    Hierarchical pooling, for :math:`h \in \{h_l, h_r\}` (the TG-GAT outputs, [B, 6, F]) and
    the frame graph A (Eq. 11, with self-loops):

    .. math::
        \text{(16)}\ S_1 = \mathrm{softmax}(GNN_1(h, A)) \in \mathbb{R}^{6 \times 2} \quad
        \text{(17)}\ X_2 = S_1^T h \quad \text{(18)}\ A_2 = S_1^T A S_1

        \text{(19)}\ S_2 = \mathrm{softmax}(GNN_2(X_2, A_2)) \in \mathbb{R}^{2 \times 1} \quad
        \text{(20)}\ X_1 = S_2^T X_2 \quad \text{(21)}\ A_1 = S_2^T A_2 S_2

    Weighted fusion with :math:`\alpha_k = \sigma(\theta_k)`, :math:`\theta_k` initialised so
    that :math:`\alpha_k = 0.5`:

    .. math::
        \text{(22)}\ fused_6 = \alpha_1 h_l + (1 - \alpha_1) h_r \quad
        \text{(23)}\ fused_2 = \alpha_2 X_{l2} + (1 - \alpha_2) X_{r2}

        \text{(24)}\ fused_1 = \alpha_3 X_{l1} + (1 - \alpha_3) X_{r1} \quad
        \text{(25)}\ F_{rl} = \max_6 fused_6 + \max_2 fused_2 + fused_1

    **The one-cluster softmax (DESIGN.md decision).** Read literally, Eq. 19 is a row-wise
    softmax over a single cluster, which is identically 1: :math:`S_2` would be constant,
    :math:`X_1` the plain sum of the two cluster features and :math:`GNN_2` would receive no
    gradient. By default (``single_cluster_softmax="nodes"``) the softmax of the one-cluster
    stage is taken over the *nodes* instead, so :math:`S_2` is a learned convex combination of
    the two clusters. ``"clusters"`` keeps the literal form (then :math:`X_1 = X_{2,1} + X_{2,2}`).
    The first stage (2 clusters) always uses the row-wise softmax of DiffPool.

    The pooling GNNs are dense GCN layers (*decision*: the paper does not name the GNN), with
    separate weights per modality; :math:`A_1` (Eq. 21) feeds nothing downstream but is
    returned for completeness. DiffPool's auxiliary link and entropy losses are not used
    (the paper trains with the PPO loss only).

    Shapes: h_r, h_l [B, T, F]; adj_r, adj_l [B, T, T] -> F_rl [B, F], plus a dict of
    intermediates (``s1_*`` [B, T, K], ``s2_*`` [B, K, 1], ``x2_*`` [B, K, F], ...).
    """

    def __init__(
        self,
        feature_dim: int = 256,
        clusters: int = 2,
        alpha_init: float = 0.5,
        single_cluster_softmax: Literal["nodes", "clusters"] = "nodes",
    ) -> None:
        super().__init__()
        self.single_cluster_softmax = single_cluster_softmax
        # GNN_1, GNN_2 per modality: r = camera (FPV), l = LiDAR (BEV)
        self.pool1_r = DenseGCN(feature_dim, clusters)
        self.pool1_l = DenseGCN(feature_dim, clusters)
        self.pool2_r = DenseGCN(feature_dim, 1)
        self.pool2_l = DenseGCN(feature_dim, 1)
        self.alpha_init = alpha_init
        self.alpha_logit = nn.Parameter(torch.empty(3))  # theta_1..3, alpha = sigmoid(theta)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """alpha_1..3 = alpha_init (0.5: theta = 0)."""
        p = self.alpha_init
        nn.init.constant_(self.alpha_logit, math.log(p / (1.0 - p)))

    @property
    def alphas(self) -> torch.Tensor:
        """alpha_1..3 = sigmoid(theta), shape [3]: weights of LiDAR at 6, 2 and 1 nodes."""
        return torch.sigmoid(self.alpha_logit)

    def pool(
        self, h: torch.Tensor, adj: torch.Tensor, gnn1: DenseGCN, gnn2: DenseGCN
    ) -> dict[str, torch.Tensor]:
        """Eq. 16-21 for one modality: h [B, T, F], adj [B, T, T] -> intermediates."""
        a = adj.to(h.dtype)
        s1 = torch.softmax(gnn1(h, a), dim=-1)  # Eq. 16, [B, T, K]
        x2, a2 = diff_pool(h, a, s1)  # Eq. 17-18, [B, K, F], [B, K, K]
        logits2 = gnn2(x2, a2)  # [B, K, 1]
        dim = -2 if self.single_cluster_softmax == "nodes" else -1
        s2 = torch.softmax(logits2, dim=dim)  # Eq. 19, [B, K, 1]
        x1, a1 = diff_pool(x2, a2, s2)  # Eq. 20-21, [B, 1, F], [B, 1, 1]
        return {"s1": s1, "x2": x2, "a2": a2, "s2": s2, "x1": x1, "a1": a1}

    def forward(
        self, h_r: torch.Tensor, h_l: torch.Tensor, adj_r: torch.Tensor, adj_l: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """:returns: (F_rl [B, F], intermediates incl. ``alphas`` [3])."""
        pr = self.pool(h_r, adj_r, self.pool1_r, self.pool2_r)
        pl = self.pool(h_l, adj_l, self.pool1_l, self.pool2_l)
        alphas = self.alphas
        a1, a2, a3 = alphas[0], alphas[1], alphas[2]
        fused6 = a1 * h_l + (1.0 - a1) * h_r  # Eq. 22, [B, T, F]
        fused2 = a2 * pl["x2"] + (1.0 - a2) * pr["x2"]  # Eq. 23, [B, K, F]
        fused1 = a3 * pl["x1"] + (1.0 - a3) * pr["x1"]  # Eq. 24, [B, 1, F]
        f_rl = fused6.amax(dim=1) + fused2.amax(dim=1) + fused1.squeeze(1)  # Eq. 25, [B, F]
        extras = {f"{k}_fpv": v for k, v in pr.items()}
        extras.update({f"{k}_bev": v for k, v in pl.items()})
        extras["alphas"] = alphas
        return f_rl, extras


class MLPFusion(nn.Module):
    """DRL-T fusion (no GHAM): both modalities' TG-GAT outputs, flattened, through an MLP.

    Shapes: h_r, h_l [B, T, F] -> F_rl [B, F] (adjacencies are ignored).
    """

    def __init__(self, feature_dim: int = 256, history: int = 6) -> None:
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(2 * history * feature_dim, feature_dim), nn.ReLU())

    def forward(
        self, h_r: torch.Tensor, h_l: torch.Tensor, adj_r: torch.Tensor, adj_l: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """:returns: (F_rl [B, F], {})."""
        x = torch.cat([h_r.flatten(1), h_l.flatten(1)], dim=-1)  # [B, 2 T F]
        return self.mlp(x), {}
