"""Per-update diagnostics: written to progress.csv and TensorBoard, finite, and right."""

import csv

import numpy as np
import pytest
import torch

from drlth.config import load_dataclass
from drlth.rl.config import TrainConfig
from drlth.rl.ppo import explained_variance
from drlth.rl.trainer import Trainer

from .fakes import fake_env_factory, tiny_model_factory

DIAGNOSTICS = (
    "value_loss",
    "explained_variance",
    "approx_kl",
    "clip_fraction",
    "entropy",
    "std_v",
    "std_w",
)


def test_explained_variance_against_the_direct_formula():
    rng = np.random.default_rng(0)
    y = rng.normal(2.0, 3.0, 500)
    yhat = 0.7 * y + rng.normal(0.0, 1.0, 500) + 5.0  # biased: the residual has a mean
    r = y - yhat
    direct = 1.0 - np.sum((r - r.mean()) ** 2) / np.sum((y - y.mean()) ** 2)
    assert explained_variance(yhat, y) == pytest.approx(direct, rel=1e-12)
    assert explained_variance(y, y) == 1.0
    assert explained_variance(np.full_like(y, y.mean()), y) == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(explained_variance(y, np.ones(5)))


def test_diagnostics_are_logged_finite_to_csv_and_tensorboard(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    cfg = load_dataclass(
        TrainConfig,
        {
            "num_envs": 2,
            "total_timesteps": 128,
            "ppo": {"n_steps": 32, "chunk_len": 16, "minibatch_size": 32},
            "model": {"name": "tiny"},
            "log": {"progress_bar": False, "tensorboard": True},
        },
    )
    tr = Trainer.create(
        cfg, tmp_path / "run", env_factory=fake_env_factory, model_factory=tiny_model_factory
    )
    with torch.no_grad():
        tr.model.log_std.copy_(torch.tensor([-1.0, -2.0]))
    tr.train()
    storage = tr.storage
    tr.close()
    with open(tmp_path / "run" / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2
    for r in rows:
        for k in DIAGNOSTICS:
            assert np.isfinite(float(r[k])), k
        assert 0.0 <= float(r["clip_fraction"]) <= 1.0 and float(r["value_loss"]) > 0
    # the first update's std is the one set above (it moves only by its gradient steps)
    assert float(rows[0]["std_v"]) == pytest.approx(np.exp(-1.0), rel=0.02)
    assert float(rows[0]["std_w"]) == pytest.approx(np.exp(-2.0), rel=0.02)
    # the last row's explained variance is that of the last rollout's values and returns
    ev = explained_variance(storage.values, storage.returns)
    assert float(rows[-1]["explained_variance"]) == pytest.approx(ev, rel=1e-6)
    acc = EventAccumulator(str(tmp_path / "run" / "tb"))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    for k in DIAGNOSTICS:
        assert f"train/{k}" in tags
        assert len(acc.Scalars(f"train/{k}")) == 2
