"""Stable-Baselines3's PPO on the same network and minibatch gives our losses and gradients."""

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch

from drlth.rl.config import PPOConfig
from drlth.rl.ppo import RolloutState, collect, minibatch_loss
from drlth.rl.ppo import advantages as fill_advantages
from drlth.rl.storage import FrameRolloutStorage

from .fakes import FakeNavVecEnv, TinyNet

sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.logger import configure  # noqa: E402
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

T = 6


def _spaces():
    obs = gym.spaces.Dict(
        {
            "fpv": gym.spaces.Box(0, 1, (T, 84, 84), np.uint8),
            "bev": gym.spaces.Box(0, 1, (T, 64, 64), np.uint8),
            "velocity": gym.spaces.Box(-np.inf, np.inf, (2,), np.float32),
            "goal": gym.spaces.Box(-np.inf, np.inf, (3,), np.float32),
        }
    )
    act = gym.spaces.Box(np.array([0, -1], np.float32), np.array([2, 1], np.float32))
    return obs, act


class _StackedEnv(gym.Env):
    """Only supplies the spaces; SB3 never steps it here."""

    def __init__(self):
        self.observation_space, self.action_space = _spaces()

    def reset(self, seed=None, options=None):
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


class NetExtractor(BaseFeaturesExtractor):
    """Wraps a drlth-contract network: features = [mean (2), value (1)]."""

    def __init__(self, observation_space, net):
        super().__init__(observation_space, features_dim=3)
        self.net = net

    def forward(self, obs):
        out = self.net(obs)
        return torch.cat([out.mean, out.value[:, None]], dim=1)


def test_same_losses_and_gradients_as_sb3_on_one_minibatch():
    torch.manual_seed(0)
    E, S = 2, 128
    model = TinyNet()
    env = FakeNavVecEnv(num_envs=E, seed=0, max_steps=9)
    obs, _ = env.reset(seed=0)
    st = FrameRolloutStorage(E, S, T)
    last, _ = collect(
        env, model, st, RolloutState.start(obs, T), 0.99, torch.Generator().manual_seed(0)
    )
    cfg = PPOConfig(n_steps=S, chunk_len=S, minibatch_size=E * S, max_grad_norm=1e9)
    fill_advantages(st, last, cfg)
    # move old log-probs away from the current policy so that clipping matters
    st.logp += np.random.default_rng(0).normal(0, 0.2, st.logp.shape).astype(np.float32)
    batch = st.chunk_batch(st.chunks(S), S)

    # SB3 with the same weights
    algo = sb3.PPO(
        "MultiInputPolicy",
        DummyVecEnv([_StackedEnv]),
        learning_rate=cfg.learning_rate,
        n_steps=E * S,
        batch_size=E * S,
        n_epochs=1,
        gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda,
        clip_range=cfg.clip_range,
        ent_coef=cfg.ent_coef,
        vf_coef=cfg.vf_coef,
        max_grad_norm=cfg.max_grad_norm,
        normalize_advantage=True,
        policy_kwargs={
            "features_extractor_class": NetExtractor,
            "features_extractor_kwargs": {"net": copy.deepcopy(model)},
            "net_arch": {"pi": [], "vf": []},
            "ortho_init": False,
            "normalize_images": False,
        },
        device="cpu",
        seed=0,
    )
    pol = algo.policy
    with torch.no_grad():
        pol.action_net.weight.copy_(torch.tensor([[1.0, 0, 0], [0, 1.0, 0]]))
        pol.action_net.bias.zero_()
        pol.value_net.weight.copy_(torch.tensor([[0, 0, 1.0]]))
        pol.value_net.bias.zero_()
        pol.log_std.copy_(model.log_std)
    pol.action_net.requires_grad_(False)
    pol.value_net.requires_grad_(False)

    buf = algo.rollout_buffer
    fpv, bev = st.stacked(batch["env"], batch["t"])
    buf.observations["fpv"][:, 0] = fpv
    buf.observations["bev"][:, 0] = bev
    buf.observations["velocity"][:, 0] = batch["velocity"]
    buf.observations["goal"][:, 0] = batch["goal"]
    buf.actions[:, 0] = batch["actions"]
    buf.log_probs[:, 0] = batch["logp"]
    buf.values[:, 0] = batch["values"]
    buf.advantages[:, 0] = batch["advantages"]
    buf.returns[:, 0] = batch["returns"]
    buf.pos, buf.full, buf.generator_ready = E * S, True, False

    captured = {}

    def fake_step(*_a, **_k):  # record the gradients instead of stepping
        for n, p in pol.features_extractor.net.named_parameters():
            captured[n] = None if p.grad is None else p.grad.clone()
        captured["log_std"] = pol.log_std.grad.clone()

    pol.optimizer.step = fake_step
    algo.set_logger(configure(None, []))
    algo._current_progress_remaining = 1.0
    algo.train()
    logged = algo.logger.name_to_value

    model.zero_grad()
    loss, stats = minibatch_loss(model, batch, cfg)
    loss.backward()

    assert stats.clip_fraction > 0.05  # the clipped branch is exercised
    assert stats.policy_loss == pytest.approx(
        logged["train/policy_gradient_loss"], rel=1e-4, abs=1e-6
    )
    assert stats.value_loss == pytest.approx(logged["train/value_loss"], rel=1e-5)
    assert -stats.entropy == pytest.approx(logged["train/entropy_loss"], rel=1e-6)
    assert stats.approx_kl == pytest.approx(logged["train/approx_kl"], rel=1e-4)
    assert stats.clip_fraction == pytest.approx(logged["train/clip_fraction"], abs=1e-6)
    assert stats.loss == pytest.approx(logged["train/loss"], rel=1e-5)
    for n, p in model.named_parameters():
        g = captured[n] if n != "log_std" else captured["log_std"]
        assert p.grad is not None and g is not None, n
        torch.testing.assert_close(p.grad, g, rtol=1e-4, atol=1e-6)
