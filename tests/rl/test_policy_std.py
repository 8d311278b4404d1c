"""Per-action initial std, the state-dependent std option and the env's action bounds."""

import numpy as np
import pytest
import torch
from gymnasium import spaces

from drlth.config import load_dataclass
from drlth.errors import ConfigError
from drlth.models import ModelConfig, build_model
from drlth.rl.config import PPOConfig, TrainConfig
from drlth.rl.ppo import RolloutState, collect, minibatch_loss
from drlth.rl.storage import FrameRolloutStorage
from drlth.rl.trainer import Trainer, default_model_factory

from .fakes import FakeNavVecEnv, fake_env_factory, tiny_model_factory

SMALL = {"name": "drlth", "feature_dim": 16, "fusion_hidden": 16, "latent_dim": 16}


def _cfg(**over):
    base = {
        "num_envs": 2,
        "total_timesteps": 64,
        "ppo": {"n_steps": 32, "chunk_len": 16, "minibatch_size": 32},
        "model": {"name": "tiny"},
        "log": {"progress_bar": False, "tensorboard": False},
    }
    base.update(over)
    return load_dataclass(TrainConfig, base)


@pytest.mark.parametrize(("value", "expected"), [([-1.0, -1.5], [-1.0, -1.5]), (-2.0, [-2, -2])])
def test_init_log_std_per_action_or_scalar_without_init_weights(tmp_path, value, expected):
    tr = Trainer.create(
        _cfg(init_log_std=value),
        tmp_path / "r",
        env_factory=fake_env_factory,
        model_factory=tiny_model_factory,
    )
    np.testing.assert_allclose(tr.model.log_std.detach().numpy(), expected)
    tr.close()


def test_bad_log_std_is_a_config_error():
    with pytest.raises(ConfigError, match="init_log_std"):
        _cfg(init_log_std=[-1.0, 3.0])
    with pytest.raises(ConfigError, match="init_log_std.*matches none"):
        _cfg(init_log_std=[-1.0, -1.0, -1.0])
    with pytest.raises(ConfigError, match="log_std_init"):
        load_dataclass(ModelConfig, {"log_std_init": [-7.0, 0.0]})
    with pytest.raises(ConfigError, match="state_std"):
        build_model({"name": "mmrl", "history": 1, "state_std": True})


def test_model_log_std_init_per_action_from_a_list():
    m = build_model(load_dataclass(ModelConfig, {**SMALL, "log_std_init": [-1.0, -2.0]}))
    np.testing.assert_allclose(m.log_std.detach().numpy(), [-1.0, -2.0])


def _obs(seed, b=4):
    g = torch.Generator().manual_seed(seed)
    return {
        "fpv": (torch.rand(b, 6, 84, 84, generator=g) < 0.5).to(torch.uint8),
        "bev": (torch.rand(b, 6, 64, 64, generator=g) < 0.5).to(torch.uint8),
        "velocity": torch.rand(b, 2, generator=g),
        "goal": torch.rand(b, 3, generator=g) * 5,
    }


def test_state_dependent_std_starts_state_free_then_varies_and_learns():
    torch.manual_seed(0)
    m = build_model(
        load_dataclass(ModelConfig, {**SMALL, "state_std": True, "log_std_init": [-1.0, -1.5]})
    )
    out = m(_obs(1))
    assert out.log_std.shape == (4, 2)
    torch.testing.assert_close(out.log_std, torch.tensor([[-1.0, -1.5]]).expand(4, 2))
    assert torch.equal(m.distribution(out).stddev, out.log_std.exp())
    with torch.no_grad():
        m.log_std_state.weight.normal_(0.0, 1.0)
    a, b = m(_obs(1)).log_std, m(_obs(2)).log_std
    assert not torch.allclose(a, b)  # depends on the state
    assert not torch.allclose(a[0], a[1])
    # the PPO loss trains it: a gradient reaches the state-dependent layer
    m2 = build_model(load_dataclass(ModelConfig, {**SMALL, "state_std": True}))
    env = FakeNavVecEnv(num_envs=2, seed=0)
    obs, _ = env.reset(seed=0)
    st = FrameRolloutStorage(2, 16, 6)
    state = RolloutState.start(obs, 6)
    collect(env, m2, st, state, 0.99, torch.Generator().manual_seed(0))
    st.advantages[:] = np.random.default_rng(0).normal(size=st.advantages.shape)
    st.returns[:] = 1.0
    cfg = PPOConfig(n_steps=16, chunk_len=16, minibatch_size=32)
    loss, _ = minibatch_loss(m2, st.chunk_batch(st.chunks(16), 16), cfg)
    loss.backward()
    assert m2.log_std_state.weight.grad.abs().sum() > 0


def test_trainer_runs_with_a_state_dependent_std(tmp_path):
    tr = Trainer.create(
        _cfg(model={**SMALL, "state_std": True}),
        tmp_path / "r",
        env_factory=fake_env_factory,
        model_factory=default_model_factory,
    )
    row = tr.train_update()
    tr.close()
    assert np.isfinite(row["std_v"]) and np.isfinite(row["policy_loss"])


class _Narrow(FakeNavVecEnv):
    single_action_space = spaces.Box(
        np.array([0.0, -0.5], np.float32), np.array([1.0, 0.5], np.float32)
    )

    def step(self, action):
        self.seen.append(np.array(action))
        return super().step(action)


def test_actions_are_clipped_to_the_env_action_space():
    from .fakes import TinyNet

    torch.manual_seed(0)
    model = TinyNet()
    with torch.no_grad():
        model.log_std.fill_(0.5)  # wide noise: many samples leave [0, 1] x [-0.5, 0.5]
    env = _Narrow(num_envs=2, seed=0)
    env.seen = []
    obs, _ = env.reset(seed=0)
    st = FrameRolloutStorage(2, 32, 6)
    collect(env, model, st, RolloutState.start(obs, 6), 0.99, torch.Generator().manual_seed(0))
    seen = np.concatenate(env.seen)
    assert seen[:, 0].max() == 1.0 and seen[:, 1].min() == -0.5 and seen[:, 1].max() == 0.5
    assert st.actions[..., 0].max() > 1.0  # the stored (sampled) actions are unclipped
