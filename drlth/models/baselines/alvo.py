"""ALVO reconstruction: a single-modality (LiDAR BEV) temporal policy.

ALVO is cited by DRL-TH as an IROS 2025 paper; no description or code of it was found, and
the DRL-TH paper says only that its single-modal perception makes its motion unstable in
dense crowds. Reconstructed here (documented as a reconstruction in docs/BASELINES.md) as
DRL-TH with the camera branch and the cross-modal fusion removed:

.. math::
    F_l^{(i)} = \\mathrm{CNN}_l(\\mathrm{BEV}_{t-5+i}),\\ i = 0..5, \\qquad
    h_l = \\text{TG-GAT}(F_l^{(0..5)}) \\ \\text{(Eq. 11-15)}, \\qquad
    F_z = \\mathrm{MLP}([\\max_i h_{l,i} \\| F_l^{(5)}], \\mathrm{FC}(g), \\mathrm{FC}(v))

The BEV encoder, TG-GAT and head are DRL-TH's own classes with the same hyperparameters, so
the comparison isolates the camera modality and GHAM.
"""

from __future__ import annotations

import torch
from torch import nn

from drlth.models.config import ModelConfig
from drlth.models.encoders import BEVEncoder
from drlth.models.heads import ActorCriticHead
from drlth.models.network import ActorCriticOutput, log_std_tensor
from drlth.models.registry import register_model
from drlth.models.tggat import TGGAT


@register_model("alvo")
class ALVO(nn.Module):
    """BEV-only temporal policy: BEV CNN per frame, TG-GAT over T frames, max-pool, head.

    Follows the ``drlth.models`` contract. :meth:`encode` ignores the FPV frames and returns a
    constant [N, 1] placeholder for them, so the PPO trainer's FPV window costs nothing.

    Shapes: see :meth:`encode` and :meth:`forward_features`.
    """

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        f = cfg.feature_dim
        self.bev_encoder = BEVEncoder(f, cfg.encoder_channels)
        self.temporal_bev = TGGAT(
            in_dim=f,
            heads=cfg.gat_heads,
            head_dim=cfg.head_dim,
            threshold=cfg.edge_threshold,
            beta=cfg.temporal_beta,
            lam=cfg.temporal_lambda,
            negative_slope=cfg.leaky_relu_slope,
            num_nodes=cfg.history,
        )
        self.head = ActorCriticHead.from_config(cfg, context_dim=2 * f)
        self.log_std = nn.Parameter(log_std_tensor(cfg.log_std_init))

    def encode(self, fpv: torch.Tensor, bev: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """:param fpv: [N, 84, 84] (ignored); :param bev: [N, 64, 64].

        :returns: (zeros [N, 1] placeholder, F_l [N, F]).
        """
        f_l = self.bev_encoder(bev)
        return f_l.new_zeros(f_l.shape[0], 1), f_l

    def forward_features(
        self,
        fr_seq: torch.Tensor,
        fl_seq: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
    ) -> ActorCriticOutput:
        """:param fr_seq: [B, T, 1] placeholder (ignored). :param fl_seq: [B, T, F] BEV features,
        oldest first. :param velocity: [B, 2]. :param goal: [B, 3]."""
        h_l, adj, att = self.temporal_bev(fl_seq)  # [B, T, F], [B, T, T], [B, H, T, T]
        context = torch.cat([h_l.max(dim=1).values, fl_seq[:, -1]], dim=-1)  # [B, 2F]
        mean, value = self.head(context, velocity, goal)
        extras = {"adjacency_bev": adj}
        if att is not None:
            extras["attention_bev"] = att
        return ActorCriticOutput(mean, value, extras)

    def forward(self, obs: dict[str, torch.Tensor]) -> ActorCriticOutput:
        """:param obs: ``bev`` [B, T, 64, 64], ``velocity`` [B, 2], ``goal`` [B, 3]
        (``fpv`` is not read)."""
        bev = obs["bev"]
        b, t = bev.shape[:2]
        f_l = self.bev_encoder(bev.flatten(0, 1)).view(b, t, -1)  # [B, T, F]
        return self.forward_features(f_l.new_zeros(b, t, 1), f_l, obs["velocity"], obs["goal"])

    def distribution(self, out: ActorCriticOutput) -> torch.distributions.Normal:
        """Diagonal Gaussian policy around ``out.mean`` with std exp(log_std) [2]."""
        return torch.distributions.Normal(out.mean, self.log_std.exp().expand_as(out.mean))
