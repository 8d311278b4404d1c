"""The DRL-TH actor-critic and its ablations DRL-T and DRL-H, one class configured by two hooks.

``DRLTH`` = encoders -> TG-GAT per modality -> GHAM -> head. The ablations override the
factory hooks :meth:`DRLTH.make_temporal` / :meth:`DRLTH.make_fusion` only; everything else
(encoders, head, caching, export) is shared, so they cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn

from drlth.models.cache import FrameCache
from drlth.models.config import ModelConfig
from drlth.models.encoders import BEVEncoder, FPVEncoder
from drlth.models.gham import GHAM, MLPFusion
from drlth.models.graph import PlainGNN
from drlth.models.heads import ActorCriticHead
from drlth.models.tggat import TGGAT


@dataclass
class ActorCriticOutput:
    """Output of a policy network.

    :ivar mean: [B, 2] action means (v [m/s] in [0, v_max], w [rad/s] in [-w_max, w_max]).
    :ivar value: [B] state value.
    :ivar log_std: [B, 2] state-dependent log-std of the policy (``state_std`` models), or
        None: the model's ``log_std`` parameter [2] is the log-std then.
    :ivar extras: introspection: ``alphas`` [B, 3] (GHAM fusion weights of LiDAR, Eq. 22-24;
        [3] with ``alpha_mode: scalar``),
        ``attention_fpv`` / ``attention_bev`` [B, H, T, T] (TG-GAT weights, Eq. 14; row i sums
        to 1), ``adjacency_fpv`` / ``adjacency_bev`` bool [B, T, T] (Eq. 11) and GHAM
        intermediates (``s1_fpv`` [B, T, 2], ``s2_fpv`` [B, 2, 1], ...). Keys present depend
        on the model: DRL-T has no GHAM keys, DRL-H no attention.
    """

    mean: torch.Tensor
    value: torch.Tensor
    extras: dict[str, torch.Tensor] = field(default_factory=dict)
    log_std: torch.Tensor | None = None


class DRLTH(nn.Module):
    """DRL-TH: per-frame CNNs, TG-GAT (Eq. 11-15), GHAM (Eq. 16-25), actor-critic head.

    Shapes: see :meth:`encode`, :meth:`forward_features`, :meth:`forward`, :meth:`step`.
    """

    supports_state_std = True  #: ``ModelConfig.state_std`` is honoured

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        f = cfg.feature_dim
        self.fpv_encoder = FPVEncoder(f, cfg.encoder_channels)  # R-CNN
        self.bev_encoder = BEVEncoder(f, cfg.encoder_channels)  # L-CNN
        self.temporal_fpv = self.make_temporal(cfg)
        self.temporal_bev = self.make_temporal(cfg)
        self.fusion = self.make_fusion(cfg)
        self.head = ActorCriticHead.from_config(cfg, context_dim=3 * f)
        self.log_std = nn.Parameter(log_std_tensor(cfg.log_std_init))
        self.log_std_state: nn.Linear | None = None
        if cfg.state_std:  # log_std(s) = log_std + FC(F_z), FC zero so it starts state-free
            self.log_std_state = nn.Linear(cfg.latent_dim, 2)
            nn.init.zeros_(self.log_std_state.weight)
            nn.init.zeros_(self.log_std_state.bias)

    # -- factory hooks (the ablations override these) ---------------------------------------
    def make_temporal(self, cfg: ModelConfig) -> nn.Module:
        """The per-modality temporal stage: TG-GAT."""
        return TGGAT(
            in_dim=cfg.feature_dim,
            heads=cfg.gat_heads,
            head_dim=cfg.head_dim,
            threshold=cfg.edge_threshold,
            beta=cfg.temporal_beta,
            lam=cfg.temporal_lambda,
            negative_slope=cfg.leaky_relu_slope,
            num_nodes=cfg.history,
        )

    def make_fusion(self, cfg: ModelConfig) -> nn.Module:
        """The multi-modal fusion stage: GHAM."""
        return GHAM(
            cfg.feature_dim,
            cfg.clusters,
            cfg.alpha_init,
            cfg.single_cluster_softmax,
            cfg.alpha_mode,
        )

    # -- the two training paths ---------------------------------------------------------------
    def encode(self, fpv: torch.Tensor, bev: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Encode single frames.

        :param fpv: [N, 84, 84] FPV masks (uint8 {0,1} or float). :param bev: [N, 64, 64].
        :returns: (F_r [N, F], F_l [N, F]).
        """
        return self.fpv_encoder(fpv), self.bev_encoder(bev)

    def forward_features(
        self,
        fr_seq: torch.Tensor,
        fl_seq: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
    ) -> ActorCriticOutput:
        """Everything after the encoders.

        :param fr_seq: [B, T, F] FPV frame features, oldest first (index T-1 = t).
        :param fl_seq: [B, T, F] BEV frame features, oldest first.
        :param velocity: [B, 2] (v [m/s], w [rad/s]).
        :param goal: [B, 3] (distance [m], cos bearing, sin bearing), robot frame.
        """
        h_r, adj_r, att_r = self.temporal_fpv(fr_seq)  # [B, T, F], [B, T, T], [B, H, T, T]
        h_l, adj_l, att_l = self.temporal_bev(fl_seq)
        return self._fuse_and_head(
            (h_r, adj_r, att_r), (h_l, adj_l, att_l), fr_seq[:, -1], fl_seq[:, -1], velocity, goal
        )

    def forward_indexed(
        self,
        fr: torch.Tensor,
        fl: torch.Tensor,
        window: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
    ) -> ActorCriticOutput:
        """``forward_features(fr[window], fl[window], ...)`` for the frame-aware update.

        Per-frame work of the temporal stage (TG-GAT's W x_j and attention halves) runs once
        per distinct frame instead of once per window slot; the result is the same.

        :param fr: [N, F] FPV features of distinct frames. :param fl: [N, F] BEV features.
        :param window: int64 [B, T] rows of ``fr`` / ``fl`` forming each window, oldest first.
        """
        temporal = []
        for stage, x in ((self.temporal_fpv, fr), (self.temporal_bev, fl)):
            if hasattr(stage, "forward_indexed"):
                temporal.append(stage.forward_indexed(x, window))
            else:
                temporal.append(stage(x[window]))
        last = window[:, -1]
        return self._fuse_and_head(temporal[0], temporal[1], fr[last], fl[last], velocity, goal)

    def _fuse_and_head(self, temporal_r, temporal_l, fr_now, fl_now, velocity, goal):
        h_r, adj_r, att_r = temporal_r
        h_l, adj_l, att_l = temporal_l
        f_rl, extras = self.fusion(h_r, h_l, adj_r, adj_l)  # [B, F]
        context = torch.cat([f_rl, fr_now, fl_now], dim=-1)  # [B, 3F]
        log_std = None
        if self.log_std_state is None:
            mean, value = self.head(context, velocity, goal)
        else:
            mean, value, f_z = self.head(context, velocity, goal, return_latent=True)
            log_std = (self.log_std + self.log_std_state(f_z)).clamp(-6.0, 1.0)  # [B, 2]
        extras["adjacency_fpv"], extras["adjacency_bev"] = adj_r, adj_l
        if att_r is not None:
            extras["attention_fpv"], extras["attention_bev"] = att_r, att_l
        return ActorCriticOutput(mean, value, extras, log_std)

    def forward(self, obs: dict[str, torch.Tensor]) -> ActorCriticOutput:
        """Full recomputation on observation stacks.

        :param obs: ``fpv`` [B, T, 84, 84], ``bev`` [B, T, 64, 64], ``velocity`` [B, 2],
            ``goal`` [B, 3].
        """
        fpv, bev = obs["fpv"], obs["bev"]
        b, t = fpv.shape[:2]
        fr, fl = self.encode(fpv.flatten(0, 1), bev.flatten(0, 1))  # [B T, F]
        return self.forward_features(
            fr.view(b, t, -1), fl.view(b, t, -1), obs["velocity"], obs["goal"]
        )

    # -- acting ----------------------------------------------------------------------------
    def new_cache(self, num_envs: int) -> FrameCache:
        """An empty :class:`FrameCache` sized for this model."""
        device = self.log_std.device
        return FrameCache(num_envs, self.cfg.history, self.cfg.feature_dim, device)

    def step(
        self,
        cache: FrameCache,
        fpv: torch.Tensor,
        bev: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
        reset: torch.Tensor | None = None,
    ) -> ActorCriticOutput:
        """Incremental acting step: encode only the newest frame, reuse the cached T-1.

        :param cache: per-environment windows, updated in place.
        :param fpv: [E, 84, 84] newest FPV frame. :param bev: [E, 64, 64] newest BEV frame.
        :param velocity: [E, 2]. :param goal: [E, 3].
        :param reset: optional bool [E]: the frame is the first of a new episode.
        """
        fr, fl = self.encode(fpv, bev)
        fr_seq, fl_seq = cache.push(fr, fl, reset)
        return self.forward_features(fr_seq, fl_seq, velocity, goal)

    def value_parameters(self) -> list[nn.Parameter]:
        """The parameters only the value depends on: the critic layer of the head."""
        return list(self.head.critic.parameters())

    def distribution(self, out: ActorCriticOutput) -> torch.distributions.Normal:
        """Diagonal Gaussian policy around ``out.mean`` with std exp(log_std) [2] or [B, 2]."""
        log_std = self.log_std if out.log_std is None else out.log_std
        return torch.distributions.Normal(out.mean, log_std.exp().expand_as(out.mean))


def log_std_tensor(value: float | tuple[float, float]) -> torch.Tensor:
    """The [2] log-std tensor of a scalar (both actions) or a (v, w) pair."""
    if isinstance(value, (tuple, list)):
        return torch.tensor([float(value[0]), float(value[1])])
    return torch.full((2,), float(value))


class DRLT(DRLTH):
    """Ablation DRL-T: no GHAM; the TG-GAT outputs of both modalities through an MLP."""

    def make_fusion(self, cfg: ModelConfig) -> nn.Module:
        """Flatten-and-MLP fusion instead of GHAM."""
        return MLPFusion(cfg.feature_dim, cfg.history)


class DRLH(DRLTH):
    """Ablation DRL-H: no TG-GAT; GHAM fed by a plain GNN (dense GCN) over the same graph."""

    def make_temporal(self, cfg: ModelConfig) -> nn.Module:
        """Plain dense GCN over the cosine frame graph instead of TG-GAT."""
        return PlainGNN(cfg.feature_dim, cfg.edge_threshold)
