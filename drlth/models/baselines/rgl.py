r"""RGL's relational graph value network and motion predictor (Chen et al., IROS 2020).

The graph has node 0 = the robot and nodes 1..N-1 = the agents (and, in this project, the
road-edge points, see :mod:`drlth.rl.rgl.state`). Sizes are those of RGL's public code:

.. math::
    x_0 = \mathrm{MLP}_r(s_r)\ (9 \to 64 \to 32), \qquad
    x_i = \mathrm{MLP}_h(s_i)\ (5 \to 64 \to 32), \qquad
    A = \mathrm{softmax}_{\text{row}}(X W_a X^\top),\ W_a \in \mathbb{R}^{32 \times 32}

    H^{(l+1)} = \mathrm{ReLU}(A H^{(l)} W^{(l)}) + H^{(l)},\ l = 0, 1,\ H^{(0)} = X, \qquad
    V(s) = \mathrm{MLP}_v(H^{(2)}_0)\ (32 \to 32 \to 100 \to 100 \to 1)

and the motion predictor maps each agent row to its next state,
:math:`\hat s_i' = \mathrm{MLP}_p(H^{(2)}_i)` (32 -> 64 -> 5). Invalid (padding) nodes are
masked out of the softmax columns, so they never influence a valid node.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from drlth.errors import ConfigError
from drlth.models.config import ModelConfig
from drlth.models.registry import register_model

#: Logit of masked columns (finite, so a row never becomes NaN).
_NEG = -1.0e9


@dataclass(frozen=True)
class RGLNetConfig:
    """Sizes of the RGL network (RGL's public code defaults)."""

    robot_dim: int = 9
    """Robot state features (see :func:`drlth.rl.rgl.state.featurize`)."""
    human_dim: int = 5
    """Agent node features (px, py, vx, vy, radius) in the robot frame."""
    embed_hidden: int = 64
    """Hidden width of the robot / agent embedding MLPs."""
    embed_dim: int = 32
    """Node feature width X (and of W_a, the GCN weights)."""
    gcn_layers: int = 2
    """GCN layers with residual connections."""
    value_hidden: tuple[int, ...] = (32, 100, 100)
    """Hidden widths of the value MLP on the robot row."""
    predictor_hidden: int = 64
    """Hidden width of the motion predictor."""

    def __post_init__(self) -> None:
        for k in ("robot_dim", "human_dim", "embed_hidden", "embed_dim", "predictor_hidden"):
            if getattr(self, k) < 1:
                raise ConfigError(f"rgl.net.{k}={getattr(self, k)!r}: must be a positive integer")
        if self.gcn_layers < 0:
            raise ConfigError(f"rgl.net.gcn_layers={self.gcn_layers}: must be >= 0")
        if any(h < 1 for h in self.value_hidden):
            raise ConfigError(f"rgl.net.value_hidden={self.value_hidden}: widths must be >= 1")


@dataclass
class RGLOutput:
    """Output of :class:`RGLNetwork`.

    :ivar value: [B] state value V(s).
    :ivar adjacency: [B, N, N] learned adjacency (rows sum to 1 over valid nodes).
    :ivar next_agents: [B, N-1, 5] motion-predictor output for the agent nodes.
    """

    value: torch.Tensor
    adjacency: torch.Tensor
    next_agents: torch.Tensor


def _mlp(sizes: list[int], last_relu: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_relu:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


@register_model("rgl")
class RGLNetwork(nn.Module):
    """Relational graph value network with a motion predictor (module docstring for equations).

    :param cfg: an :class:`RGLNetConfig`; a :class:`~drlth.models.ModelConfig` (from
        ``build_model("rgl")``) or None gives the default sizes.

    Shapes: robot [B, 9], agents [B, M, 5], mask bool [B, M] (True = valid) -> value [B],
    adjacency [B, 1+M, 1+M], next_agents [B, M, 5].
    """

    def __init__(self, cfg: RGLNetConfig | ModelConfig | None = None) -> None:
        super().__init__()
        if not isinstance(cfg, RGLNetConfig):
            cfg = RGLNetConfig()
        self.cfg = cfg
        d = cfg.embed_dim
        self.robot_mlp = _mlp([cfg.robot_dim, cfg.embed_hidden, d], last_relu=True)
        self.human_mlp = _mlp([cfg.human_dim, cfg.embed_hidden, d], last_relu=True)
        self.w_a = nn.Parameter(torch.empty(d, d))
        self.gcn = nn.ModuleList(nn.Linear(d, d, bias=False) for _ in range(cfg.gcn_layers))
        self.value_mlp = _mlp([d, *cfg.value_hidden, 1], last_relu=False)
        self.predictor = _mlp([d, cfg.predictor_hidden, cfg.human_dim], last_relu=False)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """W_a starts as a scaled identity: the first adjacency favours similar nodes."""
        with torch.no_grad():
            self.w_a.copy_(torch.eye(self.cfg.embed_dim) / self.cfg.embed_dim**0.5)

    def graph(
        self, robot: torch.Tensor, agents: torch.Tensor, mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Node features after the GCN layers and the adjacency.

        :returns: (H [B, N, 32], A [B, N, N]) with N = 1 + M.
        """
        x = torch.cat(
            [self.robot_mlp(robot).unsqueeze(1), self.human_mlp(agents)], dim=1
        )  # [B, N, D]
        valid = torch.cat([mask.new_ones(mask.shape[0], 1), mask], dim=1)  # [B, N]
        logits = x @ self.w_a @ x.transpose(1, 2)  # [B, N, N]
        logits = logits.masked_fill(~valid.unsqueeze(1), _NEG)
        adj = torch.softmax(logits, dim=-1)  # [B, N, N]
        h = x
        for layer in self.gcn:
            h = torch.relu(adj @ layer(h)) + h  # H' = ReLU(A H W) + H
        return h, adj

    def forward(self, robot: torch.Tensor, agents: torch.Tensor, mask: torch.Tensor) -> RGLOutput:
        """:param robot: [B, 9]; :param agents: [B, M, 5]; :param mask: bool [B, M]."""
        h, adj = self.graph(robot, agents, mask)
        value = self.value_mlp(h[:, 0]).squeeze(-1)  # [B]
        return RGLOutput(value, adj, self.predictor(h[:, 1:]))

    def value(self, robot: torch.Tensor, agents: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """V(s) [B] only."""
        return self.forward(robot, agents, mask).value
