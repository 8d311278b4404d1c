"""A single DRL-TH environment (Gymnasium ``Env``).

## Action Space

``Box([0, -1], [2, 1], float32)``: linear velocity v [m/s] and angular velocity
w [rad/s] of the UGV (paper section III-A). Values outside are clipped and
``info["action_clipped"]`` says so; NaN or infinite actions raise
:class:`~drlth.errors.SensorDataError`.

## Observation Space

``Dict``: ``fpv`` (T, 84, 84) uint8 camera traversability mask, ``bev``
(T, 64, 64) uint8 LiDAR traversability map (oldest frame first, T = history,
padded at episode start by repeating the first frame), ``velocity`` (v, w),
``goal`` (distance [m], cos, sin of the bearing) of the current subgoal in
the robot frame. Optional ``ranges`` (360 LiDAR ranges [m]) and ``agents``
(32 x 7 nearest agents within 15 m, robot frame) via ``extra_obs``.

## Rewards

Eq. 2-10 of the paper (:mod:`drlth.envs.reward`); every term is in ``info``
as ``r_d1, r_d2, r_time, r_c, r_b, r_v, r_w, r_u``.

## Episode End

Terminated on a collision (pedestrian, cyclist, vehicle, static obstacle or
leaving the road) or on reaching the final goal; truncated at the time limit
route length / 1 m/s + 30 s.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from drlth.envs.core import EnvCore, info_index, make_config, obs_index


class DRLTHEnv(gym.Env):
    """One environment; see the module docstring for spaces, rewards and episode end.

    :param config: a base mapping (from the registry) for :func:`make_config`.
    :param render_mode: ``rgb_array`` for a top-down view with BEV and FPV panels.
    :param kwargs: overrides (``history``, ``extra_obs``, ``weather``, ``scenario``,
        ``world``, ``reward``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self, config: dict[str, Any] | None = None, render_mode: str | None = None, **kwargs: Any
    ) -> None:
        self.env_config = make_config(config, **kwargs)
        self.core = EnvCore(self.env_config, 1)
        self.observation_space = self.core.single_observation_space
        self.action_space = self.core.single_action_space
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unsupported render_mode {render_mode!r}; use 'rgb_array'")
        self.render_mode = render_mode
        self._started = False

    @property
    def world(self):
        """The underlying batched world (one env)."""
        return self.core.world

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        # the episode layout draws from the env's own generator
        self.core.rngs[0] = self.np_random
        self.core.reset_envs(np.array([0]))
        self._started = True
        obs = obs_index(self.core.observations(), 0)
        w = self.core.world
        info = {"pose": w.robot_pose[0].copy(), "t": 0.0, "route_length_m": w.routes[0].length}
        return obs, info

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64).reshape(1, -1)
        reward, term, trunc, info = self.core.step(a)
        obs = obs_index(self.core.observations(), 0)
        return obs, float(reward[0]), bool(term[0]), bool(trunc[0]), info_index(info, 0)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from drlth.sim.render import render_panels

        return render_panels(self.core, 0)
