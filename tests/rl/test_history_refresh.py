"""After an update, the embedding windows the next rollout starts from are re-encoded."""

import numpy as np
import torch

from drlth.config import load_dataclass
from drlth.rl.config import TrainConfig
from drlth.rl.ppo import collect, evaluate_batch, gaussian_logp_entropy
from drlth.rl.trainer import Trainer

from .fakes import fake_env_factory, tiny_model_factory


def _trainer(tmp_path):
    cfg = load_dataclass(
        TrainConfig,
        {
            "num_envs": 2,
            "total_timesteps": 10_000,
            # a large step so that the encoder moves visibly in one update
            "ppo": {"n_steps": 32, "chunk_len": 16, "minibatch_size": 32, "learning_rate": 3e-2},
            "model": {"name": "tiny"},
            "env_kwargs": {"max_steps": 40},  # episodes run across the rollout boundary
            "log": {"progress_bar": False, "tensorboard": False},
        },
    )
    return Trainer.create(
        cfg, tmp_path / "run", env_factory=fake_env_factory, model_factory=tiny_model_factory
    )


def _fresh_windows(model, storage):
    E, S = storage.num_envs, storage.n_steps
    env = np.arange(E)
    idx = storage.window_index(env, np.full(E, S - 1))  # the last step's windows [E, T]
    with torch.no_grad():
        fr, fl = model.encode(
            torch.from_numpy(storage.fpv[env[:, None], idx].reshape(-1, 84, 84)),
            torch.from_numpy(storage.bev[env[:, None], idx].reshape(-1, 64, 64)),
        )
    return fr.view(E, storage.history, -1), fl.view(E, storage.history, -1)


def test_cached_windows_equal_a_fresh_encoding_after_the_update(tmp_path):
    tr = _trainer(tmp_path)
    before = {k: v.detach().clone() for k, v in tr.model.state_dict().items()}
    # what collecting leaves behind: the windows of the old encoder
    tr.storage.roll_prefix = lambda: None  # look at the storage before it rolls
    tr.train_update()
    assert not torch.equal(before["fpv_enc.2.weight"], tr.model.fpv_enc[2].weight)
    fr, fl = _fresh_windows(tr.model, tr.storage)
    torch.testing.assert_close(tr.state.fr_hist.window, fr, rtol=0, atol=1e-6)
    torch.testing.assert_close(tr.state.fl_hist.window, fl, rtol=0, atol=1e-6)
    # ... and differ from those of the encoder before the update (the stale ones)
    old = tiny_model_factory({})
    old.load_state_dict(before)
    fr_old, _ = _fresh_windows(old, tr.storage)
    assert (fr - fr_old).abs().max() > 1e-3
    tr.close()


def test_next_rollout_logp_equals_the_update_recomputation_from_its_first_step(tmp_path):
    tr = _trainer(tmp_path)
    tr.train_update()
    # collect the next rollout as the trainer does, then recompute it as the update will
    collect(tr.env, tr.model, tr.storage, tr.state, 0.99, tr.torch_gen)
    st = tr.storage
    b = st.chunk_batch(st.chunks(16), 16)
    with torch.no_grad():
        out = evaluate_batch(tr.model, b)
        logp, _ = gaussian_logp_entropy(out.mean, tr.model.log_std, torch.from_numpy(b["actions"]))
    first = b["t"] < 5  # the steps whose windows reach into the previous rollout
    assert first.sum() == 10
    np.testing.assert_allclose(logp.numpy()[first], b["logp"][first], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(out.value.numpy(), b["values"], rtol=1e-5, atol=1e-5)
    tr.close()
