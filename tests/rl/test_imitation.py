"""The decaying imitation term: in the loss, and its gradient pulls the mean to the teacher."""

import numpy as np
import pytest
import torch

from drlth.config import load_dataclass
from drlth.errors import ConfigError
from drlth.rl.config import PPOConfig, TrainConfig
from drlth.rl.ppo import RolloutState, collect, minibatch_loss
from drlth.rl.storage import FrameRolloutStorage
from drlth.rl.teacher import MixedTeacher, make_teacher
from drlth.rl.trainer import Trainer

from .fakes import FakeNavVecEnv, TinyNet, fake_env_factory, tiny_model_factory

TARGET = np.array([1.6, -0.7], np.float32)


class ConstantTeacher:
    """A teacher that always says TARGET; counts its calls."""

    def __init__(self, env):
        self.num_envs = env.num_envs
        self.calls = 0

    def act(self):
        self.calls += 1
        return np.tile(TARGET, (self.num_envs, 1))


def _batch(seed=0):
    torch.manual_seed(seed)
    model = TinyNet()
    env = FakeNavVecEnv(num_envs=2, seed=seed)
    obs, _ = env.reset(seed=seed)
    st = FrameRolloutStorage(2, 32, 6)
    teacher = ConstantTeacher(env)
    collect(
        env,
        model,
        st,
        RolloutState.start(obs, 6),
        0.99,
        torch.Generator().manual_seed(0),
        teacher=teacher,
    )
    assert teacher.calls == 32 and np.all(st.teacher_actions == TARGET)
    st.advantages[:] = np.random.default_rng(seed).normal(size=st.advantages.shape)
    st.returns[:] = np.random.default_rng(seed + 1).normal(size=st.returns.shape)
    return model, st.chunk_batch(st.chunks(16), 16)


def test_the_loss_includes_the_term():
    model, b = _batch()
    cfg = PPOConfig(n_steps=32, chunk_len=16, minibatch_size=32)
    base, st0 = minibatch_loss(model, b, cfg)
    with_im, st1 = minibatch_loss(model, b, cfg, imitation_coef=0.3, half_range=np.array([1, 2]))
    with torch.no_grad():
        mean = model.forward({k: torch.from_numpy(v) for k, v in _stacked(b).items()}).mean.numpy()
    direct = np.mean(np.sum(((mean - TARGET) / np.array([1.0, 2.0])) ** 2, -1))
    assert st1.imitation_loss == pytest.approx(direct, rel=1e-5)
    assert with_im.item() == pytest.approx(base.item() + 0.3 * direct, rel=1e-5)
    assert np.isnan(st0.imitation_loss)


def _stacked(b):
    win = b["window"]
    return {
        "fpv": b["fpv"][win],
        "bev": b["bev"][win],
        "velocity": b["velocity"],
        "goal": b["goal"],
    }


def test_its_gradient_moves_the_mean_towards_the_teacher():
    model, b = _batch(1)
    # nothing else pulls: no advantage, no value or entropy term
    b["advantages"][:] = 0.0
    cfg = PPOConfig(n_steps=32, chunk_len=16, minibatch_size=32, vf_coef=0.0, ent_coef=0.0)

    def distance():
        with torch.no_grad():
            out = model.forward({k: torch.from_numpy(v) for k, v in _stacked(b).items()})
        return np.linalg.norm(out.mean.numpy() - TARGET, axis=-1)  # [B]

    d0 = distance()
    loss, _ = minibatch_loss(model, b, cfg, imitation_coef=1.0)
    model.zero_grad()
    loss.backward()
    with torch.no_grad():
        for p in model.parameters():
            p -= 0.05 * p.grad
    d1 = distance()
    assert np.all(d1 < d0) and d1.mean() < 0.97 * d0.mean()
    # and without the term, the same step does nothing to the mean
    model2, b2 = _batch(1)
    b2["advantages"][:] = 0.0
    loss2, _ = minibatch_loss(model2, b2, cfg, imitation_coef=0.0)
    loss2.backward()
    assert all(
        p.grad is None or p.grad.abs().max() < 1e-12
        for n, p in model2.named_parameters()
        if not n.startswith("v.")
    )


def _imitation_trainer(tmp_path, **ppo):
    """A tiny-model trainer on the fake env with the imitation term (``ppo`` overrides) and
    the list that collects its teachers."""
    cfg = load_dataclass(
        TrainConfig,
        {
            "num_envs": 2,
            "total_timesteps": 64 * 8,
            "ppo": {
                "n_steps": 32,
                "chunk_len": 16,
                "minibatch_size": 32,
                "n_epochs": 1,
                "imitation_coef": 2.0,
                "imitation_decay": 0.5,
                **ppo,
            },
            "model": {"name": "tiny"},
            "curriculum": {"min_steps": 10**9},
            "log": {"progress_bar": False, "tensorboard": False},
        },
    )
    teachers = []

    def factory(env):
        teachers.append(ConstantTeacher(env))
        return teachers[-1]

    tr = Trainer.create(
        cfg,
        tmp_path / "r",
        env_factory=fake_env_factory,
        model_factory=tiny_model_factory,
        teacher_factory=factory,
    )
    return tr, teachers


def test_trainer_decays_the_coefficient_and_stops_labelling(tmp_path):
    tr, teachers = _imitation_trainer(tmp_path, learning_rate=1e-3)
    rows = [tr.train_update() for _ in range(8)]
    tr.close()
    coefs = [r["imitation_coef"] for r in rows]
    # 2 * 0.5^k while >= 1 % of 2.0 (k <= 7), then off
    assert coefs == [2.0, 1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125, 0.0]
    assert all(np.isfinite(r["imitation_loss"]) for r in rows[:7]) and np.isnan(
        rows[7]["imitation_loss"]
    )
    assert teachers[0].calls == 7 * 32  # no labels once the term is off
    assert rows[6]["imitation_loss"] < rows[0]["imitation_loss"]  # it pulled the mean


def test_trainer_holds_the_coefficient_at_its_floor(tmp_path):
    tr, teachers = _imitation_trainer(tmp_path, imitation_min=0.3)
    rows = [tr.train_update() for _ in range(10)]
    tr.close()
    # 2, 1, 0.5, then the floor for good (past the 1 % cut-off that would end the term)
    assert [r["imitation_coef"] for r in rows] == [2.0, 1.0, 0.5] + [0.3] * 7
    assert all(np.isfinite(r["imitation_loss"]) for r in rows)
    assert teachers[0].calls == 10 * 32  # the teacher keeps labelling
    with pytest.raises(ConfigError, match="imitation_min"):
        PPOConfig(imitation_coef=0.1, imitation_min=0.2)


def test_make_teacher_needs_a_simulator_and_handles_mixed_envs():
    with pytest.raises(TypeError, match="env.core"):
        make_teacher(FakeNavVecEnv(num_envs=1))
    mixed = MixedTeacher([ConstantTeacher(FakeNavVecEnv(num_envs=n)) for n in (1, 2)])
    assert mixed.act().shape == (3, 2)
    with pytest.raises(ConfigError, match="imitation"):
        PPOConfig(imitation_decay=0.0)


def test_privileged_teacher_labels_ppo_states_in_the_real_env():
    from drlth.envs import make_vec
    from drlth.rl.mixed import MixedVecEnv
    from drlth.rl.teacher import PrivilegedTeacher

    parts = [
        make_vec("DRLTH/Town02-Stage1-v0", num_envs=n, seed=s, history=1)
        for n, s in ((1, 0), (2, 1))
    ]
    env = MixedVecEnv(parts)
    obs, _ = env.reset(seed=0)
    teacher = make_teacher(env)
    assert isinstance(teacher, MixedTeacher)
    assert all(isinstance(t, PrivilegedTeacher) for t in teacher.teachers)
    torch.manual_seed(0)
    st = FrameRolloutStorage(3, 8, 6)
    collect(
        env,
        TinyNet(),
        st,
        RolloutState.start(obs, 6),
        0.99,
        torch.Generator().manual_seed(0),
        teacher=teacher,
    )
    env.close()
    lab = st.teacher_actions
    assert lab.shape == (8, 3, 2) and np.all(lab[..., 0] >= 0) and np.all(lab[..., 0] <= 2)
    assert np.abs(lab).sum() > 0 and np.all(np.abs(lab[..., 1]) <= 1)
