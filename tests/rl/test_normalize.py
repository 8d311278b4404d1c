"""Return normalisation: statistics against a direct computation, true rewards in the logs."""

import numpy as np
import torch

from drlth.rl.normalize import ReturnNormalizer, RunningMeanStd
from drlth.rl.ppo import RolloutState, collect
from drlth.rl.storage import FrameRolloutStorage

from .fakes import FakeNavVecEnv, TinyNet


def test_running_mean_std_equals_numpy_over_all_batches():
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, n) for n in (1, 5, 2, 40, 7)]
    rms = RunningMeanStd()
    for b in batches:
        rms.update(b)
    allx = np.concatenate(batches)
    assert rms.count == allx.size
    np.testing.assert_allclose([rms.mean, rms.var], [allx.mean(), allx.var()], rtol=1e-12)


def test_scaler_statistics_and_scaled_rewards_match_a_direct_computation():
    rng = np.random.default_rng(1)
    S, E, gamma = 60, 3, 0.9
    rewards = rng.normal(0.5, 2.0, (S, E))
    dones = rng.random((S, E)) < 0.1
    norm = ReturnNormalizer(E, gamma)
    assert norm.scale == 1.0  # nothing seen yet
    for t in range(S):
        norm.observe(rewards[t], dones[t])
    # reference: discounted return of the current episode, restarting after each done
    G = np.zeros((S, E))
    g = np.zeros(E)
    for t in range(S):
        g = gamma * g + rewards[t]
        G[t] = g
        g = np.where(dones[t], 0.0, g)
    assert norm.rms.count == S * E
    np.testing.assert_allclose(norm.rms.var, G.var(), rtol=1e-10)
    np.testing.assert_allclose(norm.rms.mean, G.mean(), rtol=1e-10)
    np.testing.assert_allclose(norm.scale, np.sqrt(G.var() + 1e-8), rtol=1e-10)
    # a checkpoint round trip restores the statistics and the running returns
    twin = ReturnNormalizer(E, gamma)
    twin.load_state_dict(*norm.state_dict())
    twin.observe(rewards[0], dones[0])
    norm.observe(rewards[0], dones[0])
    assert (twin.rms.var, twin.rms.count) == (norm.rms.var, norm.rms.count)


class _Recording(FakeNavVecEnv):
    def step(self, action):
        out = super().step(action)
        self.log.append(np.asarray(out[1], np.float64))
        return out


def _collect(normalize: bool):
    torch.manual_seed(0)
    model = TinyNet()
    env = _Recording(num_envs=2, seed=0, max_steps=5)
    env.log = []
    obs, _ = env.reset(seed=0)
    state = RolloutState.start(obs, 6)
    st = FrameRolloutStorage(2, 32, 6)
    norm = ReturnNormalizer(2, 0.99) if normalize else None
    _, episodes = collect(env, model, st, state, 0.99, torch.Generator().manual_seed(0), 0, norm)
    return st, episodes, np.stack(env.log), norm


def test_normalisation_changes_the_learner_rewards_only():
    st_raw, ep_raw, env_r, _ = _collect(False)
    st_n, ep_n, env_r2, norm = _collect(True)
    np.testing.assert_array_equal(env_r, env_r2)  # same rollout either way
    # episodes (logs) keep the env's own reward, identical with and without scaling
    assert len(ep_raw) == len(ep_n) > 3
    np.testing.assert_allclose([e.ret for e in ep_n], [e.ret for e in ep_raw], rtol=0, atol=1e-9)
    first = ep_n[0]
    np.testing.assert_allclose(first.ret, env_r[: first.length, 0].sum(), atol=1e-6)
    # the learner's rewards are the env's over one scale (away from truncation bootstraps)
    not_done = st_raw.dones == 0
    np.testing.assert_allclose(st_raw.rewards[not_done], env_r[not_done], atol=1e-6)
    np.testing.assert_allclose(st_n.rewards[not_done], env_r[not_done] / norm.scale, rtol=1e-5)
    assert abs(norm.scale - 1.0) > 0.1  # a scale that actually changes the rewards


def test_trainer_logs_true_returns_with_and_without_normalisation(tmp_path):
    from drlth.config import load_dataclass
    from drlth.rl.config import TrainConfig
    from drlth.rl.trainer import Trainer

    from .fakes import fake_env_factory, tiny_model_factory

    rows = {}
    for flag in (False, True):
        cfg = load_dataclass(
            TrainConfig,
            {
                "num_envs": 2,
                "total_timesteps": 64,
                "ppo": {
                    "n_steps": 32,
                    "chunk_len": 16,
                    "minibatch_size": 32,
                    "normalize_returns": flag,
                },
                "model": {"name": "tiny"},
                "log": {"progress_bar": False, "tensorboard": False},
            },
        )
        tr = Trainer.create(
            cfg,
            tmp_path / str(flag),
            env_factory=fake_env_factory,
            model_factory=tiny_model_factory,
        )
        rows[flag] = tr.train_update()
        tr.close()
    assert rows[True]["episodes"] == rows[False]["episodes"] > 0
    assert rows[True]["return_mean"] == rows[False]["return_mean"]  # the env's own reward
    assert rows[False]["return_scale"] == 1.0 and rows[True]["return_scale"] != 1.0
    assert rows[True]["value_loss"] != rows[False]["value_loss"]  # the learner's targets differ
