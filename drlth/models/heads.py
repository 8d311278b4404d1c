"""Actor-critic head of DRL-TH (Sec. III-B): [F_rl, F_r^t, F_l^t] -> F'_rl -> F_z -> (a, V)."""

from __future__ import annotations

import torch
from torch import nn


def goal_features(goal: torch.Tensor) -> torch.Tensor:
    """Goal (distance [m], cos bearing, sin bearing) [B, 3] -> (log1p(distance), cos, sin).

    ``log1p`` keeps far subgoals (tens of metres) from saturating the FC layer while staying
    nearly linear below a few metres, where the precision matters.
    """
    d = goal[:, :1].clamp_min(0.0)
    return torch.cat([torch.log1p(d), goal[:, 1:3]], dim=-1)


class ActorCriticHead(nn.Module):
    """Head shared by DRL-TH, its ablations and the baselines.

    F'_rl = MLP([F_rl, F_r^t, F_l^t]); goal and velocity each through an FC layer;
    F_z = ReLU(FC([F'_rl, goal, velocity])) (128); actor FC -> (v, w) means with
    v = v_max * sigmoid(.), w = w_max * tanh(.); critic FC -> V, no activation.

    Shapes: context [B, C_in], velocity [B, 2] (v [m/s], w [rad/s]), goal [B, 3]
    -> mean [B, 2], value [B].
    """

    @classmethod
    def from_config(cls, cfg, context_dim: int) -> ActorCriticHead:
        """The head sized by a :class:`~drlth.models.config.ModelConfig`."""
        return cls(
            context_dim=context_dim,
            hidden=cfg.fusion_hidden,
            goal_embed=cfg.goal_embed,
            velocity_embed=cfg.velocity_embed,
            latent_dim=cfg.latent_dim,
            v_max=cfg.v_max,
            w_max=cfg.w_max,
        )

    def __init__(
        self,
        context_dim: int,
        hidden: int = 256,
        goal_embed: int = 32,
        velocity_embed: int = 32,
        latent_dim: int = 128,
        v_max: float = 2.0,
        w_max: float = 1.0,
    ) -> None:
        super().__init__()
        self.v_max, self.w_max = v_max, w_max
        self.context_mlp = nn.Sequential(
            nn.Linear(context_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU()
        )
        self.goal_fc = nn.Sequential(nn.Linear(3, goal_embed), nn.ReLU())
        self.velocity_fc = nn.Sequential(nn.Linear(2, velocity_embed), nn.ReLU())
        self.latent = nn.Sequential(
            nn.Linear(hidden + goal_embed + velocity_embed, latent_dim), nn.ReLU()
        )
        self.actor = nn.Linear(latent_dim, 2)
        self.critic = nn.Linear(latent_dim, 1)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Small actor weights so that the initial means sit near (v_max/2, 0) (PPO practice)."""
        nn.init.orthogonal_(self.actor.weight, gain=0.01)
        nn.init.zeros_(self.actor.bias)
        nn.init.orthogonal_(self.critic.weight, gain=1.0)
        nn.init.zeros_(self.critic.bias)

    def forward(
        self,
        context: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
        return_latent: bool = False,
    ) -> tuple[torch.Tensor, ...]:
        """:returns: (mean [B, 2] inside [0, v_max] x [-w_max, w_max], value [B]), and F_z
        [B, 128] last when ``return_latent``."""
        vel = velocity.to(torch.float32) / torch.tensor(
            [self.v_max, self.w_max], dtype=torch.float32, device=velocity.device
        )
        f = torch.cat(
            [
                self.context_mlp(context),  # F'_rl
                self.goal_fc(goal_features(goal.to(torch.float32))),
                self.velocity_fc(vel),
            ],
            dim=-1,
        )
        f_z = self.latent(f)  # [B, 128]
        raw = self.actor(f_z)  # [B, 2]
        mean = torch.stack(
            [self.v_max * torch.sigmoid(raw[:, 0]), self.w_max * torch.tanh(raw[:, 1])], dim=-1
        )
        value = self.critic(f_z).squeeze(-1)
        return (mean, value, f_z) if return_latent else (mean, value)
