r"""RGL's discrete unicycle action set and one-step lookahead.

.. math::
    a^* = \arg\max_{a \in \mathcal{A}}\ \hat r(s, a) + \bar\gamma\, V(s'_a), \qquad
    \bar\gamma = \gamma^{\Delta t\, v_{pref}}

with :math:`s'_a` the state after holding ``a`` for one decision period
:math:`\Delta t`: the robot moves by the closed-form unicycle arc, the agents by constant
velocity (or the motion predictor), and everything is re-expressed in the new robot frame.
:math:`\hat r` is the env reward (Eq. 2-10) estimated from geometry: progress to the subgoal,
time, speed and turn terms, the acceleration penalty, and the collision penalty when a node
falls inside the (inflated) 2.2 m x 1.5 m footprint at :math:`\Delta t / 2` or :math:`\Delta t`.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from drlth.rl.rgl.config import RGLActConfig
from drlth.rl.rgl.state import (
    HALF_LENGTH_M,
    HALF_WIDTH_M,
    GraphState,
    robot_features,
    rotate,
    to_new_frame,
    unicycle_displacement,
)


def action_set(cfg: RGLActConfig) -> np.ndarray:
    """Stop + ``speeds`` x ``rotations`` unicycle commands, float32 [1 + S * R, 2] = (v, w).

    Speeds are RGL's exponential spacing mapped to (0, v_max]:
    :math:`v_k = \\frac{e^{k/S} - 1}{e - 1} v_{max}`, k = 1..S; rotations are
    ``linspace(-w_max, w_max, R)`` [rad/s] (RGL's unicycle headings as rates). With the
    defaults: 81 actions, speeds 0.26, 0.57, 0.96, 1.43, 2.00 m/s.
    """
    k = np.arange(1, cfg.speeds + 1)
    speeds = (np.exp(k / cfg.speeds) - 1.0) / (math.e - 1.0) * cfg.v_max
    rots = np.linspace(-cfg.w_max, cfg.w_max, cfg.rotations)
    grid = np.array([(v, w) for v in speeds for w in rots], np.float64)
    return np.concatenate([np.zeros((1, 2)), grid]).astype(np.float32)


def to_torch(state: GraphState) -> GraphState:
    """A :class:`GraphState` of torch tensors (float32 / bool)."""
    return GraphState(
        *(torch.as_tensor(np.asarray(getattr(state, k))) for k in state.__dataclass_fields__)
    )


def compact(state: GraphState) -> GraphState:
    """Move valid nodes first and drop the columns no state of the batch uses (same values)."""
    mask = state.mask
    n = max(1, int(mask.sum(-1).max()))
    order = torch.argsort((~mask).to(torch.int8), dim=-1, stable=True)[:, :n]  # [B, n]
    nodes = torch.gather(state.nodes, 1, order[..., None].expand(-1, -1, state.nodes.shape[-1]))
    return GraphState(state.robot, nodes, torch.gather(mask, 1, order), state.goal, state.vel)


def _collides(pos: torch.Tensor, radius: torch.Tensor, mask: torch.Tensor, margin: float):
    """Any valid node [B, A, M, 2] inside the footprint inflated by its radius -> bool [B, A]."""
    inside = (pos[..., 0].abs() < HALF_LENGTH_M + radius + margin) & (
        pos[..., 1].abs() < HALF_WIDTH_M + radius + margin
    )
    return (inside & mask).any(-1)


@torch.no_grad()
def lookahead(
    net: torch.nn.Module,
    state: GraphState,
    actions: torch.Tensor,
    cfg: RGLActConfig,
    next_agents: torch.Tensor | None = None,
) -> dict[str, torch.Tensor]:
    """Estimated value of each candidate action.

    :param net: value network ``net.value(robot [N, 9], nodes [N, M, 5], mask [N, M]) -> [N]``.
    :param state: torch :class:`GraphState` of B states.
    :param actions: [A, 2] candidate (v, w).
    :param next_agents: optional [B, M, 5] predicted node states after one decision (in the
        current frame); when None nodes move at constant velocity.
    :returns: ``q`` [B, A] = r_hat + gamma_bar V(s'), ``r_hat`` [B, A], ``value_next`` [B, A],
        ``collision`` bool [B, A].
    """
    B, M = state.nodes.shape[:2]
    A = actions.shape[0]
    dt = cfg.decision_dt
    v, w = actions[:, 0], actions[:, 1]  # [A]
    dx, dy, dth = unicycle_displacement(v, w, dt)  # [A]
    hx, hy, hth = unicycle_displacement(v, w, 0.5 * dt)
    nodes, mask = state.nodes, state.mask
    pos, vel, rad = nodes[..., 0:2], nodes[..., 2:4], nodes[..., 4]
    fut = pos + vel * dt if next_agents is None else next_agents[..., 0:2]  # [B, M, 2]
    fut_vel = vel if next_agents is None else next_agents[..., 2:4]
    mid = 0.5 * (pos + fut)
    new_pos = to_new_frame(fut[:, None], dx[None], dy[None], dth[None])  # [B, A, M, 2]
    mid_pos = to_new_frame(mid[:, None], hx[None], hy[None], hth[None])  # [B, A, M, 2]
    new_vel = rotate(fut_vel[:, None].expand(B, A, M, 2), dth[None].expand(B, A))
    m = mask[:, None].expand(B, A, M)
    r = rad[:, None].expand(B, A, M)
    coll = _collides(new_pos, r, m, cfg.clearance_m) | _collides(mid_pos, r, m, cfg.clearance_m)
    goal_new = to_new_frame(state.goal[:, None, None, :], dx[None], dy[None], dth[None]).squeeze(
        2
    )  # [B, A, 2]
    act = actions[None].expand(B, A, 2)
    robot_new = robot_features(
        goal_new, act, cfg.v_max, cfg.w_max, cfg.robot_radius, cfg.v_pref
    )  # [B, A, 9]
    new_nodes = torch.cat([new_pos, new_vel, r.unsqueeze(-1)], -1)  # [B, A, M, 5]
    new_nodes = torch.where(m.unsqueeze(-1), new_nodes, torch.zeros_like(new_nodes))
    value = net.value(
        robot_new.reshape(B * A, -1), new_nodes.reshape(B * A, M, 5), m.reshape(B * A, M)
    ).view(B, A)
    d0 = state.goal.norm(dim=-1, keepdim=True)  # [B, 1]
    d1 = goal_new.norm(dim=-1)  # [B, A]
    k = cfg.action_repeat
    u = (v[None] - state.vel[:, :1]) / cfg.control_dt  # [B, A] first-step acceleration
    r_hat = (
        cfg.progress_scale * (d0 - d1)
        + k * (cfg.time_reward + 0.1 * torch.clamp(v - 0.5, min=0.0))[None]
        - k * torch.clamp(0.5 * w * w, max=0.5)[None]
        - torch.clamp(0.1 * u * u, max=0.3)
        + cfg.collision_reward * coll.float()
    )
    return {
        "q": r_hat + cfg.gamma_bar * value,
        "r_hat": r_hat,
        "value_next": value,
        "collision": coll,
    }


def select_actions(
    net: torch.nn.Module,
    state: GraphState,
    actions: torch.Tensor,
    cfg: RGLActConfig,
    epsilon: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Greedy lookahead choice per state, epsilon-greedy when ``epsilon > 0``.

    :returns: int64 [B] indices into ``actions``.
    """
    state = compact(state)
    next_agents = None
    if cfg.propagation == "predictor":
        next_agents = net(state.robot, state.nodes, state.mask).next_agents
    q = lookahead(net, state, actions, cfg, next_agents)["q"]
    idx = q.argmax(-1).numpy()
    if epsilon > 0.0:
        if rng is None:
            raise ValueError("epsilon-greedy selection needs a numpy Generator")
        explore = rng.random(idx.shape[0]) < epsilon
        idx = np.where(explore, rng.integers(0, actions.shape[0], idx.shape[0]), idx)
    return idx.astype(np.int64)
