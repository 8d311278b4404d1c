"""A native Gymnasium ``VectorEnv``: many DRL-TH environments in one process.

State is kept as arrays over environments and stepped by the batched world;
environment ``i`` seeded with ``seed + i`` produces exactly the trajectory of a
single :class:`~drlth.envs.env.DRLTHEnv` reset with ``seed + i``.

Autoreset happens in the same step (``AutoresetMode.SAME_STEP``): when env i
ends, ``obs[i]`` is already the first observation of its next episode and the
last observation and info are in ``info["final_obs"][i]`` and
``info["final_info"][i]`` (with masks ``info["_final_obs"]``,
``info["_final_info"]``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from drlth.envs.core import EnvCore, info_index, make_config, obs_index


class DRLTHVectorEnv(VectorEnv):
    """E environments of one registered configuration.

    :param num_envs: E.
    :param config: a base mapping (from the registry) for :func:`~drlth.envs.core.make_config`.
    :param kwargs: overrides, as for the single env.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"]}

    def __init__(
        self,
        num_envs: int = 1,
        config: dict[str, Any] | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        self.env_config = make_config(config, **kwargs)
        self.core = EnvCore(self.env_config, num_envs)
        self.num_envs = int(num_envs)
        self.single_observation_space = self.core.single_observation_space
        self.single_action_space = self.core.single_action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self._started = False

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        E = self.num_envs
        if seed is None:
            seeds = [None] * E
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(E)]
        else:
            seeds = list(seed)
            if len(seeds) != E:
                raise ValueError(f"expected {E} seeds, got {len(seeds)}")
        for i, s in enumerate(seeds):
            if s is not None or not self._started:
                self.core.seed_env(i, s)
        self.core.reset_envs(np.arange(E))
        self._started = True
        w = self.core.world
        return self.core.observations(), {"pose": w.robot_pose.copy(), "t": w.time.copy()}

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        reward, term, trunc, info = self.core.step(np.asarray(actions))
        done = np.nonzero(term | trunc)[0]
        if len(done):
            final_obs_batch = self.core.observations(done)  # only the envs that ended
            final_obs = np.full(self.num_envs, None, dtype=object)
            final_info = np.full(self.num_envs, None, dtype=object)
            for j, e in enumerate(done):
                final_obs[e] = obs_index(final_obs_batch, j)
                final_info[e] = info_index(info, int(e))
            mask = np.zeros(self.num_envs, bool)
            mask[done] = True
            self.core.reset_envs(done)
            info["final_obs"] = final_obs
            info["_final_obs"] = mask
            info["final_info"] = final_info
            info["_final_info"] = mask.copy()
        obs = self.core.observations()
        return obs, reward, term, trunc, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from drlth.sim.render import render_panels

        return render_panels(self.core, 0)
