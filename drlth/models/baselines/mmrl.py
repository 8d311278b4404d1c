"""MMRL reconstruction: single-frame multi-modal concatenation policy (Huang et al., RA-L 2021).

No public code or layer table of MMRL was found (see docs/BASELINES.md). What is known: it
decouples perception from control (semantic masks instead of raw RGB, plus LiDAR), fuses the
modalities and trains with PPO in simulation. Reconstructed here as the design DRL-TH argues
against:

.. math::
    F_r = \\mathrm{CNN}_r(\\mathrm{FPV}_t), \\quad F_l = \\mathrm{CNN}_l(\\mathrm{BEV}_t), \\quad
    F_z = \\mathrm{MLP}([F_r \\| F_l], \\mathrm{FC}(g), \\mathrm{FC}(v)) \\to (a, V)

i.e. the current frame only (no history), no temporal graph, no hierarchical fusion: the two
frame features are concatenated and passed, with goal and velocity, through the same
:class:`~drlth.models.heads.ActorCriticHead` DRL-TH uses. The encoders are DRL-TH's
(:mod:`drlth.models.encoders`), so a difference in results comes from the temporal and fusion
stages, not from the CNNs. *Decision*: the LiDAR branch reads the BEV map (the PPO trainer
stores FPV and BEV frames only); a raw-scan MLP would need the trainer to store ``ranges``.
"""

from __future__ import annotations

import torch
from torch import nn

from drlth.errors import ConfigError
from drlth.models.config import ModelConfig
from drlth.models.encoders import BEVEncoder, FPVEncoder
from drlth.models.heads import ActorCriticHead
from drlth.models.network import ActorCriticOutput, log_std_tensor
from drlth.models.registry import register_model


@register_model("mmrl")
class MMRL(nn.Module):
    """Single-frame FPV-CNN + BEV-CNN, concatenated with goal and velocity, actor-critic head.

    Follows the ``drlth.models`` contract (:meth:`encode`, :meth:`forward_features`,
    :meth:`forward`, ``log_std``), so the PPO trainer and checkpoints treat it like DRL-TH.
    Uses ``cfg.feature_dim`` (F), ``fusion_hidden``, ``goal_embed``, ``velocity_embed``,
    ``latent_dim``, ``log_std_init``, ``v_max``, ``w_max``; TG-GAT / GHAM fields are unused.

    :raises ConfigError: when ``cfg.history != 1`` (MMRL sees the current frame only).
    """

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        if cfg.history != 1:
            raise ConfigError(
                f"model.history={cfg.history}: MMRL is a single-frame policy; set "
                "model.history: 1 and history: 1 in the training config"
            )
        self.cfg = cfg
        f = cfg.feature_dim
        self.fpv_encoder = FPVEncoder(f, cfg.encoder_channels)
        self.bev_encoder = BEVEncoder(f, cfg.encoder_channels)
        self.head = ActorCriticHead.from_config(cfg, context_dim=2 * f)
        self.log_std = nn.Parameter(log_std_tensor(cfg.log_std_init))

    def encode(self, fpv: torch.Tensor, bev: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """:param fpv: [N, 84, 84]; :param bev: [N, 64, 64]. :returns: (F_r, F_l) [N, F] each."""
        return self.fpv_encoder(fpv), self.bev_encoder(bev)

    def forward_features(
        self,
        fr_seq: torch.Tensor,
        fl_seq: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
    ) -> ActorCriticOutput:
        """Concatenate the newest frame features and run the head.

        :param fr_seq: [B, T, F] (only index T-1, the current frame, is read).
        :param fl_seq: [B, T, F]. :param velocity: [B, 2]. :param goal: [B, 3].
        """
        context = torch.cat([fr_seq[:, -1], fl_seq[:, -1]], dim=-1)  # [B, 2F]
        mean, value = self.head(context, velocity, goal)
        return ActorCriticOutput(mean, value, {})

    def forward(self, obs: dict[str, torch.Tensor]) -> ActorCriticOutput:
        """:param obs: ``fpv`` [B, T, 84, 84], ``bev`` [B, T, 64, 64] (newest frame used),
        ``velocity`` [B, 2], ``goal`` [B, 3]."""
        fr, fl = self.encode(obs["fpv"][:, -1], obs["bev"][:, -1])  # [B, F] each
        return self.forward_features(fr.unsqueeze(1), fl.unsqueeze(1), obs["velocity"], obs["goal"])

    def distribution(self, out: ActorCriticOutput) -> torch.distributions.Normal:
        """Diagonal Gaussian policy around ``out.mean`` with std exp(log_std) [2]."""
        return torch.distributions.Normal(out.mean, self.log_std.exp().expand_as(out.mean))
