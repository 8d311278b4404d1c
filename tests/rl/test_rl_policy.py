"""The trained-policy adapter: incremental acting equals full recomputation on the env's stacks."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from drlth.envs.robot import action_limits
from drlth.errors import CheckpointError
from drlth.history import stack_history
from drlth.models import ModelConfig, build_model
from drlth.models.checkpoint import save_model
from drlth.policies import load_policy
from drlth.rl.policy import TrainedPolicy, export_policy
from drlth.rl.ppo import torch_threads


def _episode(rng, n):
    """n observations of one episode as an env with history 6 gives them (stacks)."""
    fpv = (rng.random((n, 84, 84)) > 0.5).astype(np.uint8)
    bev = (rng.random((n, 64, 64)) > 0.5).astype(np.uint8)
    start = np.zeros(n, bool)
    start[0] = True
    fpv_s, bev_s = stack_history(fpv, start, 6), stack_history(bev, start, 6)
    vel = rng.uniform([0, -1], [2, 1], (n, 2)).astype(np.float32)
    goal = rng.normal(size=(n, 3)).astype(np.float32)
    return fpv_s, bev_s, vel, goal


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(3)
    m = build_model(ModelConfig(name="drlth")).eval()
    with torch.no_grad():  # make some means leave the bounds so clipping matters
        m.log_std.fill_(-1.0)
    return m


def test_incremental_acting_equals_recomputing_each_stack(model):
    rng = np.random.default_rng(0)
    n = 9  # longer than the history: windows slide and padding ends
    fpv_s, bev_s, vel, goal = _episode(rng, n)
    pol6, pol1 = TrainedPolicy(model), TrainedPolicy(model)
    for run in range(2):  # a second episode after reset starts afresh
        pol6.reset(seed=run)
        pol1.reset(seed=run)
        for i in range(n):
            obs6 = {"fpv": fpv_s[i], "bev": bev_s[i], "velocity": vel[i], "goal": goal[i]}
            obs1 = dict(obs6, fpv=fpv_s[i, -1:], bev=bev_s[i, -1:])
            a6, a1 = pol6.act(obs6), pol1.act(obs1)
            with torch.no_grad():
                out = model(
                    {
                        "fpv": torch.from_numpy(fpv_s[i : i + 1]),
                        "bev": torch.from_numpy(bev_s[i : i + 1]),
                        "velocity": torch.from_numpy(vel[i : i + 1]),
                        "goal": torch.from_numpy(goal[i : i + 1]),
                    }
                )
            ref = np.clip(out.mean[0].numpy(), *action_limits())
            assert a6.dtype == np.float32 and a6.shape == (2,)
            np.testing.assert_allclose(a6, ref, atol=1e-5)
            np.testing.assert_allclose(a1, ref, atol=1e-5)
            alphas = out.extras["alphas"].numpy().reshape(3)  # [1, 3]: conditioned on the input
            np.testing.assert_allclose(pol6.last_alphas, alphas, atol=1e-6)
            assert pol6.last_alphas.shape == (3,)


def test_alphas_are_nan_for_a_model_without_gham():
    torch.manual_seed(0)
    m = build_model(ModelConfig(name="drl-t"))
    fpv_s, bev_s, vel, goal = _episode(np.random.default_rng(1), 1)
    pol = TrainedPolicy(m)
    pol.act({"fpv": fpv_s[0], "bev": bev_s[0], "velocity": vel[0], "goal": goal[0]})
    assert pol.last_alphas.shape == (3,) and np.isnan(pol.last_alphas).all()


def test_export_and_load_policy_round_trip(model, tmp_path):
    src = save_model(model, tmp_path / "src")
    out = export_policy(src, tmp_path / "shipped", {"env_steps": 12})
    assert sorted(p.name for p in out.iterdir()) == [
        "config.json",
        "model.safetensors",
        "training.json",
    ]
    pol = load_policy(out)
    assert pol.name == "shipped" and set(pol.obs_keys) == {"fpv", "bev", "velocity", "goal"}
    fpv_s, bev_s, vel, goal = _episode(np.random.default_rng(2), 3)
    ref = TrainedPolicy(model)
    for i in range(3):
        obs = {"fpv": fpv_s[i], "bev": bev_s[i], "velocity": vel[i], "goal": goal[i]}
        np.testing.assert_array_equal(pol.act(obs), ref.act(obs))


def test_load_policy_refuses_a_directory_without_a_network(tmp_path):
    (tmp_path / "config.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="invalid JSON"):
        load_policy(tmp_path)


def test_torch_threads_context_restores_the_setting():
    before = torch.get_num_threads()
    want = 1 if before != 1 else 2
    with torch_threads(want):
        assert torch.get_num_threads() == want
    assert torch.get_num_threads() == before
    with torch_threads(0):  # 0 leaves it alone
        assert torch.get_num_threads() == before
