"""The algorithm registry of ``drlth train``: ``algo:``, ``--set`` overrides, load-time checks."""

from types import SimpleNamespace

import pytest
import yaml

from drlth.cli.main import main
from drlth.config import load_dataclass
from drlth.errors import ConfigError
from drlth.rl.algorithms import ALGORITHMS, apply_overrides, load_train_config
from drlth.rl.config import TrainConfig


def _write(path, data):
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_overrides_set_nested_yaml_values():
    data = {"ppo": {"n_epochs": 4}, "seed": 0}
    out = apply_overrides(
        data, ["ppo.n_epochs=2", "ppo.learning_rate=1e-4", "curriculum.stages=[a, b]", "seed=3"]
    )
    assert out == {
        "ppo": {"n_epochs": 2, "learning_rate": 1e-4},
        "seed": 3,
        "curriculum": {"stages": ["a", "b"]},
    }
    assert data == {"ppo": {"n_epochs": 4}, "seed": 0}  # not changed


def test_set_goes_through_the_strict_loader(tmp_path):
    path = _write(tmp_path / "c.yaml", {"num_envs": 4, "ppo": {"n_steps": 64}})
    algo, cfg = load_train_config(path, ["ppo.n_epochs=2", "device=cpu"])
    assert algo is ALGORITHMS["ppo"] and cfg.ppo.n_epochs == 2 and cfg.ppo.n_steps == 64
    assert cfg.device == "cpu" and cfg.algo == "ppo"


@pytest.mark.parametrize(
    "item, message",
    [
        ("ppo.n_epoch=2", "--set ppo.n_epoch=2: unknown config key(s) ppo.n_epoch"),
        ("ppo.n_epochs=two", "--set ppo.n_epochs=two: ppo.n_epochs: expected an integer"),
        ("seed.x=1", "seed is 0, not a mapping"),
        ("ppo.n_epochs", "expected KEY.PATH=VALUE"),
        ("model.nme=drlth", "--set model.nme=drlth: unknown config key(s) model.nme"),
        ("model.name=no-such-net", "unknown model 'no-such-net'"),
        ("algo=sac", "unknown algo 'sac'; choose one of ppo, rgl"),
    ],
)
def test_bad_overrides_exit_2_without_a_traceback(tmp_path, capsys, item, message):
    path = _write(tmp_path / "c.yaml", {"seed": 0})
    assert main(["train", path, "--set", item, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drlth: error: ") and message in err and "Traceback" not in err
    assert not (tmp_path / "run").exists()


def test_model_is_validated_when_the_config_loads():
    with pytest.raises(ConfigError, match="model.feature_dm"):
        load_dataclass(TrainConfig, {"model": {"name": "drlth", "feature_dm": 32}})
    with pytest.raises(ConfigError, match="model.history"):
        load_dataclass(TrainConfig, {"model": {"name": "drlth", "history": 0}})


def test_teacher_is_validated_when_the_config_loads_and_reaches_the_trainer(tmp_path):
    from drlth.rl.teacher import TeacherConfig
    from drlth.rl.trainer import Trainer

    with pytest.raises(ConfigError, match="teacher.evade"):
        load_dataclass(TrainConfig, {"teacher": {"evade": 1.5}})
    with pytest.raises(ConfigError, match="teacher.evade_s"):
        load_dataclass(TrainConfig, {"teacher": {"evade_s": -1.0}})
    cfg = load_dataclass(TrainConfig, {"teacher": {"evade_s": 1.5}, "torch_threads": 0})
    env = SimpleNamespace(core=SimpleNamespace(world=_teacher_world()))
    teacher = Trainer(cfg, tmp_path / "run").teacher_factory(env)
    assert teacher.config == TeacherConfig(evade_s=1.5)


def _teacher_world():
    from drlth.sim.world import WorldConfig

    return SimpleNamespace(num_envs=1, config=WorldConfig())


def test_rgl_config_trains_through_drlth_train(tmp_path, capsys):
    from drlth.policies import load_policy
    from drlth.rl.rgl import RGLPolicy

    cfg = {
        "algo": "rgl",
        "env_id": "DRLTH/Town02-Stage1-v0",
        "num_envs": 2,
        "imitation": {"env_steps": 16, "epochs": 1, "batch_size": 4},
        "rl": {"env_steps": 16, "batch_size": 4, "warmup": 4, "replay_size": 100},
        "log_every": 2,
    }
    path = _write(tmp_path / "rgl.yaml", cfg)
    out = tmp_path / "run"
    assert main(["train", path, "--set", "rl.gradient_steps=1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("warm start: ") and f"run: {out}" in printed
    pol = load_policy(out)
    assert isinstance(pol, RGLPolicy)
    assert yaml.safe_load((out / "config.yaml").read_text())["algo"] == "rgl"
    assert main(["train", path, "--resume", str(out)]) == 2
    assert "algo rgl: --resume is not supported" in capsys.readouterr().err
