"""Stable-Baselines3 glue for reference comparisons (tests and ``drlth bench train``).

SB3 is an optional test dependency; import this module only when it is installed.
:class:`NetExtractor` wraps a drlth-contract network as a features extractor
whose features are ``[mean (2), value (1)]``; :class:`DrlthSB3Policy` then makes
SB3's action and value heads fixed selectors of those features, so SB3 trains
exactly our network. :class:`SB3VecAdapter` presents a native drlth VectorEnv
(``history=6`` stacks, same-step autoreset) as an SB3 ``VecEnv``.
"""

from __future__ import annotations

import numpy as np
import torch
from stable_baselines3.common.policies import MultiInputActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from drlth.rl.vecinfo import final_obs_rows


class NetExtractor(BaseFeaturesExtractor):
    """Features = concat(out.mean [B, 2], out.value [B, 1]) of ``net(obs)``."""

    def __init__(self, observation_space, net: torch.nn.Module) -> None:
        super().__init__(observation_space, features_dim=3)
        self.net = net

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """[B, 3]."""
        out = self.net(obs)
        return torch.cat([out.mean, out.value[:, None]], dim=1)


class DrlthSB3Policy(MultiInputActorCriticPolicy):
    """SB3 actor-critic whose heads select mean and value from :class:`NetExtractor`."""

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        with torch.no_grad():
            self.action_net.weight.copy_(torch.tensor([[1.0, 0, 0], [0, 1.0, 0]]))
            self.action_net.bias.zero_()
            self.value_net.weight.copy_(torch.tensor([[0, 0, 1.0]]))
            self.value_net.bias.zero_()
            self.log_std.copy_(self.features_extractor.net.log_std)
        self.action_net.requires_grad_(False)
        self.value_net.requires_grad_(False)


def sb3_policy_kwargs(net: torch.nn.Module) -> dict:
    """policy_kwargs for ``PPO(DrlthSB3Policy, ...)`` wrapping ``net``."""
    return {
        "features_extractor_class": NetExtractor,
        "features_extractor_kwargs": {"net": net},
        "net_arch": {"pi": [], "vf": []},
        "ortho_init": False,
        "normalize_images": False,
    }


class SB3VecAdapter(VecEnv):
    """A drlth native VectorEnv seen as an SB3 VecEnv (terminal_observation, TimeLimit)."""

    def __init__(self, venv, seed: int = 0) -> None:
        self.venv = venv
        self._seed = seed
        self._actions = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    def reset(self):
        obs, _ = self.venv.reset(seed=self._seed)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        done = np.asarray(term) | np.asarray(trunc)
        infos = [{} for _ in range(self.num_envs)]
        rows = np.flatnonzero(done)
        if rows.size:
            fo = final_obs_rows(info, rows)
            for i, r in enumerate(rows):
                infos[r]["terminal_observation"] = {k: v[i] for k, v in fo.items()}
                infos[r]["TimeLimit.truncated"] = bool(trunc[r] and not term[r])
        return obs, np.asarray(rew, np.float32), done, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name, None)] * self.num_envs

    def set_attr(self, attr_name, value, indices=None) -> None:
        pass

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [None] * self.num_envs

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * self.num_envs


def make_sb3_ppo(venv: VecEnv, net: torch.nn.Module, ppo, seed: int):
    """Stable-Baselines3's PPO on ``venv`` wrapping ``net``, with the hyperparameters of
    ``ppo`` (a :class:`drlth.rl.config.PPOConfig`): the reference of ``drlth bench train
    --vs-sb3`` and of the learning-curve comparison."""
    from stable_baselines3 import PPO

    return PPO(
        DrlthSB3Policy,
        venv,
        learning_rate=ppo.learning_rate,
        n_steps=ppo.n_steps,
        batch_size=ppo.minibatch_size,
        n_epochs=ppo.n_epochs,
        gamma=ppo.gamma,
        gae_lambda=ppo.gae_lambda,
        clip_range=ppo.clip_range,
        ent_coef=ppo.ent_coef,
        vf_coef=ppo.vf_coef,
        max_grad_norm=ppo.max_grad_norm,
        policy_kwargs=sb3_policy_kwargs(net),
        device="cpu",
        seed=seed,
        verbose=0,
    )
