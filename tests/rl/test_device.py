"""TrainConfig.device: auto / cpu / cuda; the simulator and the storage stay on the CPU."""

import pytest
import torch

from drlth.config import load_dataclass
from drlth.errors import ConfigError
from drlth.rl.config import TrainConfig
from drlth.rl.trainer import Trainer, default_model_factory, resolve_device

from .fakes import fake_env_factory, tiny_model_factory

CUDA = torch.cuda.is_available()
SMALL = {"name": "drlth", "feature_dim": 16, "fusion_hidden": 16, "latent_dim": 16}


def _cfg(**over):
    base = {
        "num_envs": 2,
        "total_timesteps": 128,
        "ppo": {"n_steps": 32, "chunk_len": 16, "minibatch_size": 32},
        "model": {"name": "tiny"},
        "checkpoint_every": 2,
        "log": {"progress_bar": False, "tensorboard": False},
    }
    base.update(over)
    return load_dataclass(TrainConfig, base)


def test_auto_resolves_to_cuda_only_when_available():
    assert resolve_device("auto").type == ("cuda" if CUDA else "cpu")
    assert resolve_device("cpu").type == "cpu"
    with pytest.raises(ConfigError, match="device"):
        _cfg(device="gpu")


@pytest.mark.skipif(CUDA, reason="checks the error raised without CUDA")
def test_cuda_without_cuda_is_a_clear_config_error(tmp_path):
    with pytest.raises(ConfigError, match="device: cuda was requested but CUDA is not available"):
        Trainer.create(
            _cfg(device="cuda"),
            tmp_path / "r",
            env_factory=fake_env_factory,
            model_factory=tiny_model_factory,
        )


@pytest.mark.skipif(CUDA, reason="auto is cuda here")
def test_auto_and_cpu_train_identically_on_a_cpu_machine(tmp_path):
    models = []
    for dev in ("auto", "cpu"):
        tr = Trainer.create(
            _cfg(device=dev),
            tmp_path / dev,
            env_factory=fake_env_factory,
            model_factory=tiny_model_factory,
        )
        tr.train()
        tr.close()
        assert tr.device.type == "cpu"
        models.append(tr.model.state_dict())
    for k in models[0]:
        assert torch.equal(models[0][k], models[1][k]), k


@pytest.mark.skipif(not CUDA, reason="needs CUDA")
def test_cuda_trains_resumes_and_stays_close_to_cpu(tmp_path):
    rows = {}
    for dev in ("cpu", "cuda"):
        cfg = _cfg(device=dev, model=SMALL)
        tr = Trainer.create(
            cfg, tmp_path / dev, env_factory=fake_env_factory, model_factory=default_model_factory
        )
        rows[dev] = tr.train_update()
        assert next(tr.model.parameters()).device.type == dev
        tr.train()
        tr.close()
    # same seeds, same CPU noise: the first rollout's episodes agree up to float rounding
    assert rows["cpu"]["episodes"] == rows["cuda"]["episodes"]
    assert rows["cuda"]["return_mean"] == pytest.approx(rows["cpu"]["return_mean"], abs=1e-3)
    res = Trainer.resume(
        tmp_path / "cuda", env_factory=fake_env_factory, model_factory=default_model_factory
    )
    assert res.state.fr_hist.window.device.type == "cuda"
    res.close()
