"""The curriculum switch: validation-based promotion, retained Task 1 envs, critic warm-up."""

import csv
import json

import numpy as np
import pytest
import torch

from drlth.config import load_dataclass
from drlth.errors import ConfigError
from drlth.rl.config import CurriculumConfig, TrainConfig
from drlth.rl.curriculum import Curriculum
from drlth.rl.mixed import MixedVecEnv
from drlth.rl.trainer import Trainer, default_model_factory

from .fakes import FakeNavVecEnv, fake_env_factory, seeker_model_factory, tiny_model_factory

STAGES = ["Fake/Stage1", "Fake/Stage2"]


def _cfg(**over):
    base = {
        "num_envs": 4,
        "total_timesteps": 4 * 32 * 6,
        "ppo": {"n_steps": 32, "chunk_len": 16, "minibatch_size": 32, "n_epochs": 1},
        "model": {"name": "tiny"},
        "env_kwargs": {"max_steps": 20},
        "init_log_std": 1.0,  # a noisy training policy
        "curriculum": {
            "stages": STAGES,
            "min_steps": 128,
            "window": 8,
            "promote_sr": 0.9,
            "validation_every": 2,
            "validation_episodes": 8,
        },
        "checkpoint_every": 2,
        "log": {"progress_bar": False, "tensorboard": False},
    }
    for k, v in over.items():
        base[k] = {**base[k], **v} if isinstance(v, dict) and k in base else v
    return load_dataclass(TrainConfig, base)


class Recorder:
    """Env factory that records what it was asked for and the seeds of every reset."""

    def __init__(self):
        self.made, self.resets = [], []

    def __call__(self, env_id, num_envs, seed, history=1, **kw):
        self.made.append((env_id, num_envs, seed))
        env = FakeNavVecEnv(num_envs=num_envs, seed=seed, history=history, **kw)
        reset = env.reset

        def logged_reset(seed=None):
            self.resets.append((env_id, num_envs, seed))
            return reset(seed=seed)

        env.reset = logged_reset
        return env


def test_validation_rule_unit():
    c = Curriculum(CurriculumConfig(promote_sr=0.8, min_steps=100, validation_every=3))
    c.record([True] * 50, 60)
    assert not c.needs_validation() and not c.should_promote()  # min_steps not met
    c.record([True] * 50, 60)
    assert c.needs_validation() and not c.should_promote()  # a full rolling SR is not enough
    c.record_validation(0.5)
    assert not c.should_promote()
    c.record([], 10)
    c.record([], 10)
    assert not c.needs_validation()
    c.record([], 10)
    assert c.needs_validation()  # validation_every updates later
    c.record_validation(0.85)
    twin = Curriculum(c.cfg)
    twin.load_state_dict(c.state_dict())
    assert twin.should_promote() and c.should_promote()
    c.promote()
    assert c.val_sr is None and c.is_last and not c.needs_validation()


def test_bad_curriculum_values_are_config_errors():
    with pytest.raises(ConfigError, match="promote_on"):
        CurriculumConfig(promote_on="best")
    with pytest.raises(ConfigError, match="stage2_task1_fraction"):
        CurriculumConfig(stage2_task1_fraction=1.0)
    with pytest.raises(ConfigError, match="critic_warmup_updates"):
        load_dataclass(TrainConfig, {"critic_warmup_updates": -1})


@pytest.mark.parametrize("rule", ["validation", "rolling"])
def test_promotion_follows_the_deterministic_policy_on_validation_seeds(tmp_path, rule):
    rec = Recorder()
    cfg = _cfg(curriculum={"promote_on": rule, "min_steps": 200})
    tr = Trainer.create(cfg, tmp_path / "r", env_factory=rec, model_factory=seeker_model_factory)
    rows = [tr.train_update() for _ in range(4)]
    tr.close()
    rolling = [r["rolling_sr"] for r in rows]
    assert max(rolling) < 0.9  # the noisy training policy never reaches promote_sr ...
    if rule == "rolling":
        assert all(r["stage"] == 0 for r in rows) and all(np.isnan(r["val_sr"]) for r in rows)
        return
    # ... its mean does: validated once min_steps (200: update 2) are met, then promoted
    assert [np.isnan(r["val_sr"]) for r in rows[:2]] == [True, False]
    assert rows[1]["val_sr"] == 1.0 and rows[1]["stage"] == 0 and rows[2]["stage"] == 1
    # validation episodes: seeds 990,000 + i in waves of num_envs, on the stage's env
    val = [(e, n, s) for e, n, s in rec.resets if s is not None and s >= 990_000]
    assert val == [("Fake/Stage1", 4, 990_000), ("Fake/Stage1", 4, 990_004)]
    # training resets (stage 2's included) stay below the validation range
    train = [s + n - 1 for _e, n, s in rec.resets if s is not None and s < 990_000]
    assert len(train) == 3 and max(train) < 990_000


def test_stage2_keeps_a_share_of_task1_envs_and_resumes_exactly(tmp_path):
    over = {
        "curriculum": {"promote_on": "rolling", "promote_sr": 0.0, "min_steps": 64, "window": 1}
    }
    rec = Recorder()
    tr = Trainer.create(
        _cfg(**over), tmp_path / "a", env_factory=rec, model_factory=tiny_model_factory
    )
    tr.train()
    tr.close()
    stage2 = [m for m in rec.made if m[0] == "Fake/Stage2"]
    # 25 % of 4 envs keep Task 1 (stage 1's scenario), the rest run stage 2
    assert ("Fake/Stage1", 1, stage2[0][2] - 1) in rec.made and stage2[0][1] == 3
    with open(tmp_path / "a" / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    later = [r for r in rows if r["stage"] == "1"]
    assert later and any(r["sr_task1"] not in ("", "nan") for r in later)
    # exact resume through the mixed env's state
    part = Trainer.create(
        _cfg(**over), tmp_path / "b", env_factory=fake_env_factory, model_factory=tiny_model_factory
    )
    part.train(max_updates=4)
    part.close()
    res = Trainer.resume(
        tmp_path / "b", env_factory=fake_env_factory, model_factory=tiny_model_factory
    )
    assert isinstance(res.env, MixedVecEnv)
    res.train()
    res.close()
    for (n, p), (_, q) in zip(tr.model.state_dict().items(), res.model.state_dict().items()):
        assert torch.equal(p, q), n


def test_retained_share_rounds_and_can_be_off(tmp_path):
    for frac, n1 in ((0.0, 0), (0.25, 1), (0.5, 2)):
        cfg = _cfg(curriculum={"stage2_task1_fraction": frac})
        tr = Trainer.create(
            cfg,
            tmp_path / str(frac),
            env_factory=fake_env_factory,
            model_factory=tiny_model_factory,
        )
        tr.curriculum.promote()
        assert tr.retained_envs == n1
        tr.close()


SMALL = {"name": "drlth", "feature_dim": 16, "fusion_hidden": 16, "latent_dim": 16}


def test_critic_warmup_after_a_cloned_start_and_after_a_promotion(tmp_path):
    from drlth.models.checkpoint import save_model

    torch.manual_seed(0)
    save_model(default_model_factory(SMALL), tmp_path / "bc")
    over = {
        "model": SMALL,
        "init_weights": str(tmp_path / "bc"),
        "critic_warmup_updates": 2,
        "curriculum": {
            "promote_on": "rolling",
            "promote_sr": 0.0,
            "min_steps": 3 * 128,
            "window": 1,
        },
    }
    tr = Trainer.create(
        _cfg(**over),
        tmp_path / "r",
        env_factory=fake_env_factory,
        model_factory=default_model_factory,
    )

    def snap():
        return {k: v.detach().clone() for k, v in tr.model.state_dict().items()}

    critic = {"head.critic.weight", "head.critic.bias"}
    flags = []
    for _ in range(6):
        before = snap()
        row = tr.train_update()
        after = snap()
        changed = {k for k in before if not torch.equal(before[k], after[k])}
        flags.append(row["critic_warmup"])
        if row["critic_warmup"]:
            assert changed == critic  # policy, std and shared layers frozen
        else:
            assert changed > critic and "log_std" in changed  # the whole model learns
    tr.close()
    # 2 warm-up updates after the cloned start; promotion after update 3; 2 more after it
    assert flags == [1.0, 1.0, 0.0, 1.0, 1.0, 0.0]


def test_a_cloned_critic_is_rescaled_to_normalised_returns_once(tmp_path):
    from drlth.models.checkpoint import save_model

    torch.manual_seed(0)
    save_model(default_model_factory(SMALL), tmp_path / "bc")
    over = {
        "model": SMALL,
        "init_weights": str(tmp_path / "bc"),
        "critic_warmup_updates": 2,
        "ppo": {"learning_rate": 1e-12},  # the updates themselves move nothing visible
        "curriculum": {"min_steps": 10**9},
    }
    tr = Trainer.create(
        _cfg(**over),
        tmp_path / "r",
        env_factory=fake_env_factory,
        model_factory=default_model_factory,
    )
    w0 = tr.model.head.critic.weight.detach().clone()
    b0 = tr.model.head.critic.bias.detach().clone()
    tr.train_update()
    scale = tr.normalizer.scale
    assert abs(scale - 1.0) > 0.05
    torch.testing.assert_close(tr.model.head.critic.weight, w0 / scale, rtol=1e-4, atol=1e-7)
    torch.testing.assert_close(tr.model.head.critic.bias, b0 / scale, rtol=1e-4, atol=1e-7)
    tr.train_update()  # only once
    torch.testing.assert_close(tr.model.head.critic.weight, w0 / scale, rtol=1e-4, atol=1e-7)
    tr.close()


def test_validated_models_are_kept_as_best_stage1(tmp_path):
    cfg = _cfg(model=SMALL, curriculum={"min_steps": 128, "promote_sr": 1.0})
    tr = Trainer.create(
        cfg, tmp_path / "r", env_factory=fake_env_factory, model_factory=default_model_factory
    )
    rows = [tr.train_update() for _ in range(4)]
    tr.close()
    vals = [(r["val_sr"], r["update"]) for r in rows if not np.isnan(r["val_sr"])]
    assert [u for _, u in vals] == [1, 3]  # min_steps met at update 1, then every 2
    top = max(v for v, _ in vals)
    last_top = max(u for v, u in vals if v == top)  # ties: the later
    best = tmp_path / "r" / "best_stage1"
    sel = json.loads((best / "selection.json").read_text())
    assert (sel["val_sr"], sel["update"], sel["stage"]) == (top, last_top, 1)
    assert sel["first_seed"] == 990_000 and sel["episodes"] == 8
    from drlth.policies import load_policy

    assert load_policy(best) is not None  # an eval checkpoint


def test_best_model_is_replaced_only_by_an_equal_or_better_validation(tmp_path):
    from drlth.models.checkpoint import load_model

    tr = Trainer.create(
        _cfg(model=SMALL),
        tmp_path / "r",
        env_factory=fake_env_factory,
        model_factory=default_model_factory,
    )
    best = tmp_path / "r" / "best_stage1"

    def actor_weights():
        return {k: v.clone() for k, v in tr.model.state_dict().items() if "critic" not in k}

    tr._keep_best(0.5, 0, STAGES[0])
    kept = actor_weights()
    with torch.no_grad():
        for p in tr.model.parameters():
            p.add_(1.0)
    tr._keep_best(0.25, 0, STAGES[0])  # worse: the 0.5 model stays
    assert json.loads((best / "selection.json").read_text())["val_sr"] == 0.5
    saved = load_model(best).state_dict()
    assert all(torch.equal(saved[k], v) for k, v in kept.items())
    tr._keep_best(0.5, 0, STAGES[0])  # a tie: the later model
    saved = load_model(best).state_dict()
    assert all(torch.equal(saved[k], v) for k, v in actor_weights().items())
    tr._keep_best(float("nan"), 0, STAGES[0])  # no validation: nothing changes
    assert json.loads((best / "selection.json").read_text())["val_sr"] == 0.5
    assert tr.best_val == {0: 0.5}
    tr.save()
    tr.close()
    res = Trainer.resume(
        tmp_path / "r", env_factory=fake_env_factory, model_factory=default_model_factory
    )
    assert res.best_val == {0: 0.5}  # a resumed run keeps the bar
    res.close()
