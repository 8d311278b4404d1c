import csv

import numpy as np
import pytest
import torch
import yaml

from drlth.config import load_dataclass, read_yaml
from drlth.errors import ConfigError, SensorDataError
from drlth.rl.config import CurriculumConfig, TrainConfig
from drlth.rl.curriculum import Curriculum
from drlth.rl.logger import COLUMNS
from drlth.rl.trainer import Trainer

from .fakes import fake_env_factory, tiny_model_factory

F = {"env_factory": fake_env_factory, "model_factory": tiny_model_factory}


def _cfg(**over):
    base = {
        "num_envs": 2,
        "total_timesteps": 384,
        "ppo": {"n_steps": 32, "chunk_len": 16, "minibatch_size": 32, "n_epochs": 2},
        "checkpoint_every": 2,
        "model": {"name": "tiny"},
        "curriculum": {"min_steps": 64, "window": 4, "promote_sr": 0.0},
        "log": {"progress_bar": False, "tensorboard": False},
    }
    base.update(over)
    return load_dataclass(TrainConfig, base)


def _rows(run):
    with open(run / "progress.csv") as f:
        return list(csv.DictReader(f))


def test_short_run_writes_config_logs_and_checkpoint(tmp_path):
    tr = Trainer.create(_cfg(), tmp_path / "run", **F)
    tr.train()
    tr.close()
    run = tmp_path / "run"
    saved = load_dataclass(TrainConfig, read_yaml(run / "config.yaml"))
    assert saved == _cfg()
    rows = _rows(run)
    assert len(rows) == 6 and list(rows[0]) == list(COLUMNS)
    assert int(rows[-1]["global_step"]) == 384
    assert {r["stage"] for r in rows} == {"0", "1"}  # promoted after 64 steps of stage 1
    assert all(np.isfinite(float(r["value_loss"])) for r in rows)
    assert float(rows[0]["r_time_mean"]) < 0  # every reward term is logged per episode
    assert (run / "checkpoints" / "latest").read_text().strip() == "update_00000006"


def test_resumed_run_equals_uninterrupted_run(tmp_path):
    full = Trainer.create(_cfg(), tmp_path / "a", **F)
    full.train()
    full.close()
    part = Trainer.create(_cfg(), tmp_path / "b", **F)
    part.train(max_updates=2)  # checkpoint at update 2, then "crash"
    part.train_update()  # progress after the checkpoint is lost
    part.close()
    res = Trainer.resume(tmp_path / "b", **F)
    assert res.updates == 2
    res.train()
    res.close()
    for (n, p), (_, q) in zip(full.model.state_dict().items(), res.model.state_dict().items()):
        assert torch.equal(p, q), n
    ra, rb = _rows(tmp_path / "a"), _rows(tmp_path / "b")
    assert len(ra) == len(rb) == 6
    for x, y in zip(ra, rb):
        x.pop("steps_per_s"), y.pop("steps_per_s")
        assert x == y


def test_nan_observation_stops_without_checkpoint(tmp_path):
    cfg = _cfg(env_kwargs={"nan_at_step": 40}, checkpoint_every=1)
    cfg = load_dataclass(TrainConfig, {**_cfg_dict(cfg), "curriculum": {"min_steps": 10**9}})
    tr = Trainer.create(cfg, tmp_path / "run", **F)
    with pytest.raises(SensorDataError, match="'goal' holds 1 non-finite"):
        tr.train()
    tr.close()
    ck = tmp_path / "run" / "checkpoints"
    assert sorted(p.name for p in ck.iterdir() if p.is_dir()) == ["update_00000001"]
    assert len(_rows(tmp_path / "run")) == 1


def _cfg_dict(cfg):
    from drlth.config import to_dict

    return to_dict(cfg)


def test_unknown_key_and_bad_values_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="ppo.learnig_rate"):
        load_dataclass(TrainConfig, {"ppo": {"learnig_rate": 1e-3}})
    with pytest.raises(ConfigError, match="chunk_len"):
        load_dataclass(TrainConfig, {"ppo": {"n_steps": 30, "chunk_len": 16}})
    tr = Trainer.create(_cfg(), tmp_path / "run", **F)
    tr.train(max_updates=2)
    tr.close()
    with pytest.raises(ConfigError, match="num_envs"):
        Trainer.resume(tmp_path / "run", cfg=_cfg(num_envs=4), **F)


def test_paper_config_files_load_strictly():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "configs"
    paper = load_dataclass(TrainConfig, read_yaml(root / "drlth_town02_paper.yaml"))
    p = paper.ppo
    assert (p.learning_rate, p.gamma, p.gae_lambda, p.minibatch_size) == (1e-4, 0.99, 0.95, 256)
    assert (p.ent_coef, p.clip_range) == (0.01, 0.1)
    assert paper.curriculum.stages == ("DRLTH/Town02-Stage1-v0", "DRLTH/Town02-Stage2-v0")
    load_dataclass(TrainConfig, read_yaml(root / "quick.yaml"))
    assert yaml.safe_load((root / "quick.yaml").read_text())


def test_promotion_rule():
    c = Curriculum(
        CurriculumConfig(
            promote_sr=0.75, window=4, min_steps=100, max_steps=1000, promote_on="rolling"
        )
    )
    c.record([True, True, True, True], 50)
    assert not c.should_promote()  # too few steps
    c.record([False], 60)
    assert c.rolling_sr() == 0.75 and c.should_promote()
    c.record([False], 0)
    assert not c.should_promote()  # SR 0.5 over the last 4
    c.record([], 900)
    assert c.should_promote()  # max_steps reached
    c.promote()
    assert c.env_id.endswith("Stage2-v0") and c.is_last and not c.should_promote()


def test_wall_time_limit_stops_after_the_passing_update_with_a_checkpoint(tmp_path):
    tr = Trainer.create(_cfg(), tmp_path / "run", **F)
    tr.train(max_seconds=1e-9)  # the first update already passes the limit
    tr.close()
    assert tr.updates == 1 and tr.global_step == 64  # not the 6 updates of total_timesteps
    assert (tmp_path / "run" / "checkpoints" / "latest").read_text().strip() == "update_00000001"


def test_bf16_precision_trains_drlth_encoders_and_needs_them(tmp_path):
    from drlth.models.encoders import FPVEncoder
    from drlth.rl.trainer import default_model_factory

    with pytest.raises(ConfigError, match="precision"):
        load_dataclass(TrainConfig, {"precision": "fp16"})
    with pytest.raises(ConfigError, match="FPV/BEV encoders"):
        Trainer.create(_cfg(precision="bf16"), tmp_path / "tiny", **F)
    model = {"name": "drlth", "feature_dim": 16, "fusion_hidden": 16, "latent_dim": 16}
    cfg = _cfg(precision="bf16", model=model)
    tr = Trainer.create(
        cfg, tmp_path / "run", env_factory=fake_env_factory, model_factory=default_model_factory
    )
    before = tr.model.fpv_encoder.conv[0].weight.detach().clone()
    row = tr.train_update()
    tr.close()
    assert all(m.precision == "bf16" for m in tr.model.modules() if isinstance(m, FPVEncoder))
    assert np.isfinite(row["value_loss"]) and np.isfinite(row["policy_loss"])
    assert not torch.equal(before, tr.model.fpv_encoder.conv[0].weight)  # it learned
