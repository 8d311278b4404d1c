"""RGL's graph state from our observations, and its kinematic propagation for the lookahead.

Everything is in the robot frame (x forward, y left, robot at the origin heading +x), the
rotated joint state of RGL's code: a state after a candidate action is re-expressed in the
robot frame of that future pose, so V sees every state the same way.

Robot features (9, *decision*: RGL's (px, py, vx, vy, r, gx, gy, v_pref, theta) are world
quantities; in the robot frame px = py = theta = 0 carry nothing, so those slots hold the
angular velocity and the goal bearing instead)::

    [v / v_max, w / w_max, gx / 10, gy / 10, log1p(d_g), cos b, sin b, radius, v_pref / v_max]

with (gx, gy) the subgoal clipped to +-10 m. Node features (5, as RGL): px, py, vx, vy,
radius of

* every valid row of ``obs["agents"]`` (pedestrians, cyclists, vehicles, static obstacles;
  velocities are the agents' own in robot-frame axes), and
* *departure*: ``edge_rays`` **road-edge points**: the first non-free BEV cell along rays
  from the robot (radius 0, velocity 0). RGL's own scenes have no road; without these it
  cannot see where the drivable area ends and leaving it is a collision here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from drlth.envs.robot import HALF_LENGTH, HALF_WIDTH

#: BEV cell side [m] and size (drlth.sim.sensors: 64 cells over 30 m, heading-up).
BEV_CELL_M = 30.0 / 64.0
BEV_SIZE = 64
#: Radius given to a road-edge point [m].
EDGE_RADIUS_M = 0.0
#: Robot footprint half-extents [m] (the env's robot, :mod:`drlth.envs.robot`).
HALF_LENGTH_M, HALF_WIDTH_M = HALF_LENGTH, HALF_WIDTH


@dataclass
class GraphState:
    """A batch of RGL states (numpy or torch arrays).

    :ivar robot: [B, 9] robot features. :ivar nodes: [B, M, 5] node features.
    :ivar mask: bool [B, M] valid nodes. :ivar goal: [B, 2] subgoal (x, y) [m], robot frame.
    :ivar vel: [B, 2] robot (v [m/s], w [rad/s]).
    """

    robot: np.ndarray | torch.Tensor
    nodes: np.ndarray | torch.Tensor
    mask: np.ndarray | torch.Tensor
    goal: np.ndarray | torch.Tensor
    vel: np.ndarray | torch.Tensor


def robot_features(
    goal_xy, vel, v_max: float = 2.0, w_max: float = 1.0, radius: float = 1.43, v_pref: float = 2.0
):
    """The 9 robot features from goal (x, y) [..., 2] and velocity (v, w) [..., 2] (numpy/torch)."""
    lib = torch if isinstance(goal_xy, torch.Tensor) else np
    gx, gy = goal_xy[..., 0], goal_xy[..., 1]
    d = lib.sqrt(gx * gx + gy * gy)
    safe = lib.where(d > 1e-9, d, lib.ones_like(d))
    c = lib.where(d > 1e-9, gx / safe, lib.ones_like(d))
    s = lib.where(d > 1e-9, gy / safe, lib.zeros_like(d))
    cols = [
        vel[..., 0] / v_max,
        vel[..., 1] / w_max,
        lib.clip(gx, -10.0, 10.0) / 10.0,
        lib.clip(gy, -10.0, 10.0) / 10.0,
        lib.log1p(d),
        c,
        s,
        lib.full_like(d, radius),
        lib.full_like(d, v_pref / v_max),
    ]
    return lib.stack(cols, -1)


def edge_points(bev: np.ndarray, rays: int = 16, max_range_m: float = 14.5) -> np.ndarray:
    """Road-edge points: the first non-free cell along ``rays`` rays of the BEV map.

    :param bev: uint8 [B, 64, 64], row 0 farthest ahead, column 0 far left; cell (i, j) centre
        at x = (31.5 - i) c, y = (31.5 - j) c.
    :returns: float32 [B, rays, 3] = x, y [m] (robot frame), valid (1 where a non-free cell
        was met within ``max_range_m``).
    """
    B = bev.shape[0]
    ang = np.arange(rays) * (2.0 * math.pi / rays)
    step = 0.5 * BEV_CELL_M
    dist = np.arange(1, int(max_range_m / step) + 1) * step  # [K]
    # skip samples under the robot footprint: those cells may be anything
    x = np.cos(ang)[:, None] * dist[None]  # [R, K]
    y = np.sin(ang)[:, None] * dist[None]
    inside = (np.abs(x) < HALF_LENGTH_M) & (np.abs(y) < HALF_WIDTH_M)
    half = BEV_SIZE / 2
    row = np.clip(np.floor(half - x / BEV_CELL_M).astype(np.int64), 0, BEV_SIZE - 1)
    col = np.clip(np.floor(half - y / BEV_CELL_M).astype(np.int64), 0, BEV_SIZE - 1)
    free = bev[:, row, col] > 0  # [B, R, K]
    free |= inside[None]
    blocked = ~free
    hit = blocked.any(-1)  # [B, R]
    first = np.argmax(blocked, axis=-1)  # [B, R]
    d = dist[first]
    out = np.zeros((B, rays, 3), np.float32)
    out[..., 0] = np.where(hit, np.cos(ang)[None] * d, 0.0)
    out[..., 1] = np.where(hit, np.sin(ang)[None] * d, 0.0)
    out[..., 2] = hit
    return out


def featurize(obs: dict[str, np.ndarray], edge_rays: int = 16, **robot_kw) -> GraphState:
    """Batched observations -> :class:`GraphState` (numpy).

    :param obs: ``goal`` [B, 3], ``velocity`` [B, 2], ``agents`` [B, 32, 7], ``bev``
        [B, T, 64, 64] or [B, 64, 64] (newest frame used).
    :returns: nodes [B, 32 + edge_rays, 5]: the agents first, then the road-edge points.
    """
    goal = np.asarray(obs["goal"], np.float32).reshape(-1, 3)
    B = goal.shape[0]
    norm = np.maximum(np.hypot(goal[:, 1], goal[:, 2]), 1e-9)
    goal_xy = np.stack([goal[:, 0] * goal[:, 1] / norm, goal[:, 0] * goal[:, 2] / norm], -1)
    vel = np.asarray(obs["velocity"], np.float32).reshape(B, 2)
    agents = np.asarray(obs["agents"], np.float32).reshape(B, -1, 7)
    bev = np.asarray(obs["bev"])
    if bev.ndim == 4:
        bev = bev[:, -1]
    bev = bev.reshape(B, BEV_SIZE, BEV_SIZE)
    M = agents.shape[1]
    nodes = np.zeros((B, M + edge_rays, 5), np.float32)
    mask = np.zeros((B, M + edge_rays), bool)
    nodes[:, :M] = agents[:, :, :5]
    mask[:, :M] = agents[:, :, 6] > 0.5
    if edge_rays:
        e = edge_points(bev, edge_rays)
        nodes[:, M:, 0:2] = e[..., :2]
        nodes[:, M:, 4] = EDGE_RADIUS_M
        mask[:, M:] = e[..., 2] > 0.5
    nodes[~mask] = 0.0
    robot = robot_features(goal_xy, vel, **robot_kw).astype(np.float32)
    return GraphState(robot, nodes, mask, goal_xy.astype(np.float32), vel)


def unicycle_displacement(
    v: torch.Tensor, w: torch.Tensor, dt: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    r"""Closed-form unicycle motion at constant (v, w) for ``dt`` from the origin, heading +x.

    .. math:: \Delta x = \frac{v}{w}\sin(w\,dt),\quad \Delta y = \frac{v}{w}(1 - \cos(w\,dt)),
        \quad \Delta\theta = w\,dt \quad (\Delta x = v\,dt,\ \Delta y = 0 \text{ as } w \to 0)

    :returns: (dx, dy, dtheta), each shaped like ``v``.
    """
    th = w * dt
    small = th.abs() < 1e-6
    w_safe = torch.where(small, torch.ones_like(w), w)
    dx = torch.where(small, v * dt, v / w_safe * torch.sin(th))
    dy = torch.where(small, v * w * dt * dt / 2, v / w_safe * (1 - torch.cos(th)))
    return dx, dy, th


def to_new_frame(xy: torch.Tensor, dx, dy, dth) -> torch.Tensor:
    """Points [..., K, 2] of the old robot frame in the frame of pose (dx, dy, dth) [...]."""
    c, s = torch.cos(dth)[..., None], torch.sin(dth)[..., None]
    px = xy[..., 0] - dx[..., None]
    py = xy[..., 1] - dy[..., None]
    return torch.stack([c * px + s * py, -s * px + c * py], -1)


def rotate(vec: torch.Tensor, dth) -> torch.Tensor:
    """Vectors [..., K, 2] rotated into a frame turned by ``dth`` [...]."""
    c, s = torch.cos(dth)[..., None], torch.sin(dth)[..., None]
    return torch.stack([c * vec[..., 0] + s * vec[..., 1], -s * vec[..., 0] + c * vec[..., 1]], -1)
