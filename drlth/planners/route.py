"""Route follower: pure pursuit on the subgoal, slowing down for turns.

It ignores obstacles: it is the floor every other method must beat, and it
shows how much of a score comes from simply following the route.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drlth.envs.robot import V_MAX, W_MAX
from drlth.planners.base import clip_action, goal_xy, require


@dataclass(frozen=True)
class RouteConfig:
    """Parameters of :class:`RouteFollower`."""

    v_max: float = 2.0  #: cruise speed [m/s]
    min_lookahead_m: float = 2.0  #: lower bound of the pursuit distance [m]
    turn_in_place_rad: float = 1.2  #: bearing beyond which the robot turns almost in place
    slow_exponent: float = 2.0  #: v = v_max cos(bearing)^n for |bearing| < turn_in_place


class RouteFollower:
    """Pure pursuit: curvature ``kappa = 2 sin(alpha) / L`` to the subgoal at bearing alpha.

    ``w = v kappa``; ``v = v_max cos(alpha)^n`` (slow in turns); when the
    curvature asks more than ``w_max`` the speed is reduced to keep the arc.
    """

    name = "route"
    obs_keys: tuple[str, ...] = ("goal", "velocity")

    def __init__(self, config: RouteConfig | None = None):
        self.config = config or RouteConfig()

    def reset(self, seed: int | None = None) -> None:
        """No internal state."""

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """(2,) float32 [v, w] toward the subgoal."""
        require(obs, ("goal",), self.name)
        cfg = self.config
        gx, gy = goal_xy(obs)
        dist = math.hypot(gx, gy)
        if dist < 1e-6:
            return clip_action(0.0, 0.0)
        alpha = math.atan2(gy, gx)
        if abs(alpha) > cfg.turn_in_place_rad:
            return clip_action(0.1, math.copysign(W_MAX, alpha))
        look = max(dist, cfg.min_lookahead_m)
        kappa = 2.0 * math.sin(alpha) / look  # [1/m]
        v = min(cfg.v_max, V_MAX) * math.cos(alpha) ** cfg.slow_exponent
        if abs(kappa) * v > W_MAX:
            v = W_MAX / abs(kappa)
        return clip_action(v, v * kappa)
