"""GHAM: graph hierarchical abstraction module for multi-modal fusion (paper Sec. III-D, Eq. 16-25).

Equation numbers are the project's (docs/DECISIONS.md, "Equation numbers": our number, the
LaTeX source's and the function of each); from R_time (our Eq. 5) on the LaTeX source in
``shared/paper`` numbers each equation one lower, so GHAM's Eq. 16-25 are its 15-24.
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

    Weighted fusion with :math:`\alpha_k = \sigma(\theta_k)`, initialised so that
    :math:`\alpha_k = 0.5`:

    .. math::
        \text{(22)}\ fused_6 = \alpha_1 h_l + (1 - \alpha_1) h_r \quad
        \text{(23)}\ fused_2 = \alpha_2 X_{l2} + (1 - \alpha_2) X_{r2}

        \text{(24)}\ fused_1 = \alpha_3 X_{l1} + (1 - \alpha_3) X_{r1} \quad
        \text{(25)}\ F_{rl} = \max_6 fused_6 + \max_2 fused_2 + fused_1

    **Input-conditioned alphas (DESIGN.md section 8 decision).** By default
    (``alpha_mode="conditioned"``) :math:`\theta = W [X_{l1}, X_{r1}] + b` [B, 3], a linear
    map of the two modalities' pooled (one-node) features, with :math:`W = 0` and
    :math:`b = \mathrm{logit}(\alpha_{init})` at the start, so every alpha is 0.5 at init
    for every input. Why: the paper's text describes three learnable weights
    "initialised at 0.5 and constrained by a sigmoid", i.e. global scalars, but its Fig. 8
    shows the alphas changing along an episode and with the weather, which global scalars
    cannot do once trained. The text and the figure disagree; the figure is an experimental
    result, so the reading that can produce it is the default. ``alpha_mode="scalar"`` keeps
    the literal form (one :math:`\theta_k` each); old checkpoints, whose config has no
    ``alpha_mode``, load as ``scalar`` (:mod:`drlth.models.checkpoint`), and scalar weights
    load into a conditioned GHAM as :math:`W = 0, b = \theta` (the same alphas).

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
    intermediates (``s1_*`` [B, T, K], ``s2_*`` [B, K, 1], ``x2_*`` [B, K, F], ...,
    ``alphas`` [B, 3] conditioned or [3] scalar).
    """

    def __init__(
        self,
        feature_dim: int = 256,
        clusters: int = 2,
        alpha_init: float = 0.5,
        single_cluster_softmax: Literal["nodes", "clusters"] = "nodes",
        alpha_mode: Literal["conditioned", "scalar"] = "conditioned",
    ) -> None:
        super().__init__()
        if alpha_mode not in ("conditioned", "scalar"):
            raise ValueError(f"alpha_mode must be 'conditioned' or 'scalar', got {alpha_mode!r}")
        self.single_cluster_softmax = single_cluster_softmax
        self.alpha_mode = alpha_mode
        # GNN_1, GNN_2 per modality: r = camera (FPV), l = LiDAR (BEV)
        self.pool1_r = DenseGCN(feature_dim, clusters)
        self.pool1_l = DenseGCN(feature_dim, clusters)
        self.pool2_r = DenseGCN(feature_dim, 1)
        self.pool2_l = DenseGCN(feature_dim, 1)
        self.alpha_init = alpha_init
        if alpha_mode == "scalar":
            self.alpha_logit = nn.Parameter(torch.empty(3))  # theta_1..3, alpha = sigmoid(theta)
        else:  # theta = W [X_l1, X_r1] + b; skip_init: no draw from the RNG (set below)
            self.alpha_net = nn.utils.skip_init(nn.Linear, 2 * feature_dim, 3)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """alpha_1..3 = alpha_init for every input (0.5: theta = 0; conditioned: W = 0)."""
        p = self.alpha_init
        logit = math.log(p / (1.0 - p))
        if self.alpha_mode == "scalar":
            nn.init.constant_(self.alpha_logit, logit)
        else:
            nn.init.zeros_(self.alpha_net.weight)
            nn.init.constant_(self.alpha_net.bias, logit)

    @property
    def alphas(self) -> torch.Tensor:
        """alpha_1..3 = sigmoid(theta), shape [3]: weights of LiDAR at 6, 2 and 1 nodes
        (conditioned: the input-free part sigmoid(b); per-input alphas are in ``forward``'s
        extras)."""
        if self.alpha_mode == "scalar":
            return torch.sigmoid(self.alpha_logit)
        return torch.sigmoid(self.alpha_net.bias)

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        # scalar weights (old checkpoints) into a conditioned GHAM: W = 0, b = theta
        old = prefix + "alpha_logit"
        if self.alpha_mode == "conditioned" and old in state_dict:
            theta = state_dict.pop(old)
            state_dict.setdefault(
                prefix + "alpha_net.weight", torch.zeros_like(self.alpha_net.weight)
            )
            state_dict.setdefault(prefix + "alpha_net.bias", theta.clone())
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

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
        if self.alpha_mode == "scalar":
            alphas = self.alphas  # [3]
            a1, a2, a3 = alphas[0], alphas[1], alphas[2]
        else:
            pooled = torch.cat([pl["x1"][:, 0], pr["x1"][:, 0]], dim=-1)  # [B, 2F]
            alphas = torch.sigmoid(self.alpha_net(pooled))  # [B, 3]
            a1, a2, a3 = (alphas[:, k].view(-1, 1, 1) for k in range(3))  # [B, 1, 1] each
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
