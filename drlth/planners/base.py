"""Shared pieces of the classical planners: action bounds, observation decoding.

Planners read observation keys only (ARCHITECTURE.md "Environment"):

* ``goal (3,)``: (distance [m], cos bearing, sin bearing) of the subgoal in the
  robot frame (x forward, y left);
* ``velocity (2,)``: the robot's (v [m/s], w [rad/s]);
* ``ranges (360,)``: LiDAR ranges [m], beam 0 straight ahead, counter-clockwise;
* ``agents (32, 7)``: px, py, vx, vy, radius, class, valid in the robot frame.
  *Assumption*: (vx, vy) is the agent's own (world) velocity expressed in the
  robot-frame axes, not the velocity relative to the robot.
"""

from __future__ import annotations

import numpy as np

from drlth.errors import SensorDataError

#: Action bounds of the env: v in [0, 2] m/s, w in [-1, 1] rad/s.
V_MIN, V_MAX = 0.0, 2.0
W_MIN, W_MAX = -1.0, 1.0
#: Robot footprint half-extents [m] (2.2 m x 1.5 m box centred on the pose).
HALF_LENGTH, HALF_WIDTH = 1.1, 0.75
#: LiDAR maximum range [m] (returns at or beyond it are "no hit").
LIDAR_RANGE_M = 15.0


def clip_action(v: float, w: float) -> np.ndarray:
    """(v, w) clipped to the action bounds, as float32 (2,); NaN becomes a stop."""
    if not (np.isfinite(v) and np.isfinite(w)):
        return np.zeros(2, dtype=np.float32)
    return np.array([min(max(v, V_MIN), V_MAX), min(max(w, W_MIN), W_MAX)], dtype=np.float32)


def require(obs: dict, keys: tuple[str, ...], who: str) -> None:
    """Raise :class:`SensorDataError` when an observation key is missing."""
    for k in keys:
        if k not in obs:
            raise SensorDataError(
                f"{who} needs observation key {k!r}; the env gave {sorted(obs)}. "
                f"Create the env with the optional keys enabled."
            )


def goal_xy(obs: dict) -> np.ndarray:
    """Subgoal position (x, y) [m] in the robot frame, from ``obs['goal']``."""
    g = np.asarray(obs["goal"], dtype=np.float64).reshape(-1)
    if g.shape[0] != 3 or not np.all(np.isfinite(g)):
        raise SensorDataError(f"obs['goal'] must be 3 finite numbers, got {g}")
    d, c, s = g
    norm = np.hypot(c, s)
    if norm > 1e-9:
        c, s = c / norm, s / norm
    return np.array([d * c, d * s])


def velocity(obs: dict) -> tuple[float, float]:
    """(v, w) of the robot from ``obs['velocity']``."""
    vel = np.asarray(obs["velocity"], dtype=np.float64).reshape(-1)
    return float(vel[0]), float(vel[1])


def lidar_points(ranges, max_range: float = LIDAR_RANGE_M, stride: int = 1) -> np.ndarray:
    """Hit points [N, 2] in the robot frame from LiDAR ranges (returns >= max_range dropped)."""
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    n = r.shape[0]
    ang = np.arange(n) * (2.0 * np.pi / n)
    keep = np.isfinite(r) & (r < max_range - 1e-3) & (r > 0.0)
    keep[np.arange(n) % stride != 0] = False
    return np.column_stack([r[keep] * np.cos(ang[keep]), r[keep] * np.sin(ang[keep])])


def valid_agents(agents) -> np.ndarray:
    """Rows of ``obs['agents']`` with valid == 1, shape [M, 7]."""
    a = np.asarray(agents, dtype=np.float64).reshape(-1, 7)
    return a[a[:, 6] > 0.5]
