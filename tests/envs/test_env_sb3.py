"""Stable-Baselines3's PPO trains on the environment unchanged (tests-only dependency)."""

import numpy as np
import pytest

sb3 = pytest.importorskip("stable_baselines3")


def test_sb3_ppo_trains_a_few_thousand_steps():
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    from drlth.envs import make

    torch.manual_seed(0)
    env = make("DRLTH/Town02-Task1-v0", history=1)
    sb3_check_env(env, warn=False)
    model = PPO(
        "MultiInputPolicy",
        env,
        n_steps=512,
        batch_size=128,
        n_epochs=2,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [32]},
        verbose=0,
    )
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=2048)
    assert model.num_timesteps >= 2048
    after = list(model.policy.parameters())
    assert all(torch.isfinite(p).all() for p in after)
    assert any(not torch.equal(a, b) for a, b in zip(after, before))
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.shape == np.shape(action)
