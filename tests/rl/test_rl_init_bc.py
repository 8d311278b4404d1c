"""Warm starts: init_weights loads a network into a new run; behaviour cloning fits labels."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from drlth.config import load_dataclass
from drlth.errors import ConfigError
from drlth.models import ModelConfig, build_model
from drlth.models.checkpoint import save_model
from drlth.rl.bc import collect_demos, fit_bc
from drlth.rl.config import TrainConfig
from drlth.rl.ppo import evaluate_batch
from drlth.rl.trainer import Trainer

from .fakes import FakeNavVecEnv, TinyNet, fake_env_factory


def _cfg(init, name="drlth", **over):
    return load_dataclass(
        TrainConfig,
        {
            **over,
            "num_envs": 2,
            "model": {"name": name},
            "init_weights": str(init),
            "ppo": {"n_steps": 128},
            "curriculum": {"stages": ["fake"]},
            "log": {"csv": False, "tensorboard": False, "progress_bar": False},
        },
    )


def test_init_weights_start_a_new_run_from_a_saved_network(tmp_path):
    torch.manual_seed(5)
    src = build_model(ModelConfig(name="drlth", log_std_init=-1.5))
    save_model(src, tmp_path / "init")
    tr = Trainer.create(_cfg(tmp_path / "init"), tmp_path / "run", env_factory=fake_env_factory)
    try:
        got, want = tr.model.state_dict(), src.state_dict()
        assert got.keys() == want.keys()
        for k in want:
            torch.testing.assert_close(got[k], want[k], rtol=0, atol=0)
        assert torch.allclose(tr.model.log_std, torch.full((2,), -1.5))
    finally:
        tr.close()


def test_init_log_std_replaces_only_the_exploration_noise_of_the_warm_start(tmp_path):
    torch.manual_seed(6)
    src = build_model(ModelConfig(name="drlth", log_std_init=-1.5))
    save_model(src, tmp_path / "init")
    cfg = _cfg(tmp_path / "init", init_log_std=-3.0)
    tr = Trainer.create(cfg, tmp_path / "run", env_factory=fake_env_factory)
    try:
        assert torch.equal(tr.model.log_std.detach(), torch.full((2,), -3.0))
        got, want = tr.model.state_dict(), src.state_dict()
        for k in want:
            if k != "log_std":
                torch.testing.assert_close(got[k], want[k], rtol=0, atol=0)
    finally:
        tr.close()
    with pytest.raises(ConfigError, match="init_log_std"):
        _cfg(tmp_path / "init", init_log_std=float("nan"))


def test_init_weights_of_another_architecture_are_refused(tmp_path):
    save_model(build_model(ModelConfig(name="drl-t")), tmp_path / "init")
    with pytest.raises(ConfigError, match="does not fit"):
        Trainer.create(_cfg(tmp_path / "init"), tmp_path / "run", env_factory=fake_env_factory)


class _Bearing:
    """Expert: v = 1, w = sin(bearing) of the goal."""

    def reset(self, seed=None):
        pass

    def act(self, obs):
        return np.array([1.0, obs["goal"][2]], np.float32)


def test_demos_hold_clean_labels_and_discounted_returns():
    env = FakeNavVecEnv(num_envs=2, seed=0, max_steps=9)
    st, summary = collect_demos(env, _Bearing, 32, noise_std=(0.3, 0.3), seed=1, gamma=0.9)
    # labels are the expert's clean action of the stored observation, not the noisy one
    np.testing.assert_allclose(st.actions[:, :, 0], 1.0)
    np.testing.assert_allclose(st.actions[:, :, 1], st.goal[:, :, 2], atol=1e-6)
    # returns: G_t = r_t + 0.9 G_{t+1}, cut at episode ends and at the recording's end
    g = np.zeros(2)
    for t in range(31, -1, -1):
        g = st.rewards[t] + 0.9 * g * (1.0 - st.dones[t])
        np.testing.assert_allclose(st.returns[t], g, rtol=1e-5, atol=1e-5)
    assert summary["samples"] == 64 and summary["episodes"] >= 2


def test_fit_bc_reduces_the_imitation_error():
    env = FakeNavVecEnv(num_envs=2, seed=0, max_steps=9)
    st, _ = collect_demos(env, _Bearing, 64, seed=2)
    torch.manual_seed(0)
    net = TinyNet()
    batch = st.chunk_batch(st.chunks(32), 32)  # all 128 samples

    def mse():
        with torch.no_grad():
            out = evaluate_batch(net, batch)
        return float(((out.mean - torch.from_numpy(batch["actions"])) ** 2).mean())

    before = mse()
    fit_bc(net, st, epochs=30, lr=1e-2, chunk_len=32, minibatch_size=64, log=lambda _: 0)
    assert mse() < 0.3 * before


class _BatchTeacher:
    """Batched teacher: v = 1, w = sin(bearing), from the env's last observation."""

    def __init__(self, env):
        self.env = env

    def act(self):
        return np.stack([np.ones(self.env.num_envs), self.env._obs()["goal"][:, 2]], 1)


class _Stop:
    """Student that never moves."""

    obs_keys = ("goal", "velocity")

    def reset(self, seed=None):
        pass

    def act(self, obs):
        return np.zeros(2, np.float32)


def test_dagger_executes_the_student_and_labels_with_the_teacher():
    env = FakeNavVecEnv(num_envs=2, seed=0, max_steps=5)
    teacher = _BatchTeacher(env)
    st, summary = collect_demos(
        env, None, 20, noise_std=(0.0, 0.0), seed=1, teacher=teacher, student_factory=_Stop
    )
    # labels are the teacher's action ...
    np.testing.assert_allclose(st.actions[:, :, 0], 1.0)
    np.testing.assert_allclose(st.actions[:, :, 1], st.goal[:, :, 2], atol=1e-6)
    # ... while the robot executed the student's: it never moved, never reached a goal
    assert env.v.max() == 0.0
    assert summary["success_rate"] == 0.0 and summary["episodes"] == 2 * 4


def test_batched_student_acts_as_one_trained_policy_per_env():
    from drlth.rl.bc import BatchedStudent, dagger_student

    torch.manual_seed(3)
    net = TinyNet()
    runs = []
    for kw in ({"student_factory": dagger_student(net)}, {"student": BatchedStudent(net, 2, 6)}):
        env = FakeNavVecEnv(num_envs=2, seed=0, max_steps=5)
        st, summary = collect_demos(
            env, None, 16, noise_std=(0.0, 0.0), seed=1, teacher=_BatchTeacher(env), **kw
        )
        runs.append((st, summary))
    (a, sa), (b, sb) = runs
    assert sa["episodes"] == sb["episodes"] >= 4  # windows restart at episode ends
    # the same executed actions give the same trajectory (the slow reference: one per env)
    np.testing.assert_allclose(a.goal, b.goal, atol=1e-5)
    np.testing.assert_allclose(a.velocity, b.velocity, atol=1e-5)


def test_demos_file_round_trips_and_never_unpickles(tmp_path):
    from drlth.errors import CheckpointError
    from drlth.rl.bc import DEMO_ARRAYS, load_demos, save_demos

    env = FakeNavVecEnv(num_envs=2, seed=0, max_steps=9)
    st, summary = collect_demos(env, _Bearing, 32, seed=1, history=3)
    path = save_demos(st, tmp_path / "d.npz", {"episodes": summary["episodes"]})
    back, meta = load_demos(path)
    assert back.history == 3 and meta == {"episodes": summary["episodes"]}
    for k in DEMO_ARRAYS:
        np.testing.assert_array_equal(getattr(back, k), getattr(st, k))
    bad = tmp_path / "bad.npz"
    np.savez(bad, fpv=np.array([{"a": 1}], dtype=object))
    with pytest.raises(CheckpointError, match="bad.npz"):
        load_demos(bad)
