"""Short training runs of each baseline improve its return over the untrained policy.

The runs use the small goal-reaching fake env (tests/baselines/baselines_fakes.py) so that a
test takes seconds; a real-env smoke test checks the baselines on Town02 observations.
"""

import numpy as np
import torch
from baselines_fakes import goal_env_factory, mean_return

import drlth.models.baselines  # noqa: F401
from drlth.config import load_dataclass
from drlth.rl.config import TrainConfig
from drlth.rl.rgl.config import RGLConfig
from drlth.rl.rgl.policy import RGLPolicy
from drlth.rl.rgl.trainer import RGLTrainer
from drlth.rl.trainer import Trainer


def _ppo_act(model, history):
    def act(obs):
        with torch.no_grad():
            t = {k: torch.from_numpy(np.repeat(obs[k], history, 1)) for k in ("fpv", "bev")}
            t["velocity"], t["goal"] = (
                torch.from_numpy(obs["velocity"]),
                torch.from_numpy(obs["goal"]),
            )
            return model(t).mean.numpy()

    return act


def _ppo_cfg(name, history):
    return load_dataclass(
        TrainConfig,
        {
            "num_envs": 8,
            "history": history,
            "total_timesteps": 8 * 64 * 12,
            "model": {
                "name": name,
                "history": history,
                "feature_dim": 32,
                "fusion_hidden": 64,
                "latent_dim": 64,
            },
            "ppo": {
                "n_steps": 64,
                "chunk_len": 16,
                "minibatch_size": 128,
                "n_epochs": 4,
                "learning_rate": 1.0e-3,
            },
            "curriculum": {"stages": ["fake"], "min_steps": 10**9},
            "log": {"progress_bar": False, "tensorboard": False, "csv": False},
            "torch_threads": 1,
        },
    )


def _check_ppo_baseline(tmp_path, name, history):
    tr = Trainer.create(_ppo_cfg(name, history), tmp_path / name, env_factory=goal_env_factory)
    before = mean_return(_ppo_act(tr.model.eval(), history))
    tr.train()
    tr.close()
    after = mean_return(_ppo_act(tr.model.eval(), history))
    assert after > before + 0.5, (before, after)


def test_mmrl_short_ppo_run_improves_return(tmp_path):
    _check_ppo_baseline(tmp_path, "mmrl", 1)


def test_alvo_short_ppo_run_improves_return(tmp_path):
    _check_ppo_baseline(tmp_path, "alvo", 6)


def _rgl_act(policy):
    def act(obs):
        E = obs["goal"].shape[0]
        out = []
        for e in range(E):
            policy.reset(0)
            out.append(policy.act({k: v[e] for k, v in obs.items()}))
        return np.stack(out)

    return act


def test_rgl_warm_start_and_value_learning_improve_return(tmp_path):
    cfg = load_dataclass(
        RGLConfig,
        {
            "num_envs": 8,
            # no progress term in r_hat: the goal is reached only through the learned value
            "act": {"control_dt": 0.5, "action_repeat": 1, "progress_scale": 0.0, "edge_rays": 0},
            "imitation": {"planner": "route", "env_steps": 8 * 64, "epochs": 30},
            "rl": {"env_steps": 8 * 48, "warmup": 100, "target_update": 20, "gradient_steps": 2},
            "log_every": 10,
        },
    )
    tr = RGLTrainer(cfg, tmp_path / "rgl", env_factory=goal_env_factory)
    before = mean_return(_rgl_act(RGLPolicy(tr.net, cfg.act)))
    stats = tr.warm_start()
    assert stats["demo_samples"] > 100 and stats["il_loss_last"] < stats["il_loss_first"]
    after_il = mean_return(_rgl_act(RGLPolicy(tr.net, cfg.act)))
    rows = tr.train()
    after = mean_return(_rgl_act(RGLPolicy(tr.net, cfg.act)))
    assert rows and np.isfinite(rows[-1]["loss"])
    assert after_il > before + 0.5, (before, after_il)
    assert after > before + 0.5, (before, after_il, after)


def test_real_env_smoke():
    """RGL acts and MMRL / ALVO run on real Town02 observations."""
    import drlth.envs as envs
    from drlth.models import ModelConfig, build_model
    from drlth.models.baselines import RGLNetwork

    env = envs.make("DRLTH/Town02-Task2-v0", extra_obs=("agents",))
    obs, _ = env.reset(seed=3)
    pol = RGLPolicy(RGLNetwork())
    pol.reset(3)
    for _ in range(4):
        a = pol.act(obs)
        assert 0.0 <= a[0] <= 2.0 and -1.0 <= a[1] <= 1.0
        obs, *_ = env.step(a)
    t = {k: torch.from_numpy(obs[k][None]) for k in ("fpv", "bev", "velocity", "goal")}
    alvo = build_model(ModelConfig(name="alvo"))
    mmrl = build_model(ModelConfig(name="mmrl", history=1))
    with torch.no_grad():
        for m, o in ((alvo, t), (mmrl, {**t, "fpv": t["fpv"][:, -1:], "bev": t["bev"][:, -1:]})):
            out = m(o)
            assert out.mean.shape == (1, 2) and torch.isfinite(out.value).all()
