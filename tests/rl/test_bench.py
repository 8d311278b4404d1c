import argparse

import pytest

import drlth.bench.train as bench

from .fakes import fake_env_factory, tiny_model_factory


def test_bench_measures_the_whole_loop(monkeypatch):
    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    args = p.parse_args(["--num-envs", "2", "--n-steps", "128", "--updates", "1", "--epochs", "1"])
    calls = []

    def fake_measure(cfg, updates, env_factory=None, model_factory=None):
        calls.append((cfg.curriculum.stages, cfg.ppo.minibatch_size, updates))
        return bench.__dict__["_orig"](cfg, updates, fake_env_factory, tiny_model_factory)

    monkeypatch.setitem(bench.__dict__, "_orig", bench.measure_ours)
    monkeypatch.setattr(bench, "measure_ours", fake_measure)
    out = bench.run(args)
    assert calls == [(("DRLTH/Town02-Task2-v0",), 256, 1)]
    assert out["env_steps_per_s"] > 0 and "ratio_vs_sb3" not in out


def test_real_drlth_network_gradients_equal_stacked(monkeypatch):
    """The frame-aware path with the real DRL-TH network (skipped until drlth.models exists)."""
    models = pytest.importorskip("drlth.models")
    import numpy as np
    import torch

    from drlth.rl.ppo import evaluate_batch
    from drlth.rl.storage import FrameRolloutStorage

    torch.manual_seed(0)
    net = models.build_model(models.ModelConfig(name="drlth"))
    st = FrameRolloutStorage(1, 8, 6)
    rng = np.random.default_rng(0)
    st.fpv[:] = rng.integers(0, 2, st.fpv.shape, dtype=np.uint8)
    st.bev[:] = rng.integers(0, 2, st.bev.shape, dtype=np.uint8)
    st.age[:, 0] = [3, 4, 5, 0, 1, 2, 3, 4]
    st.velocity[:] = rng.normal(size=st.velocity.shape)
    st.goal[:] = rng.normal(size=st.goal.shape)
    b = st.chunk_batch(st.chunks(4), 4)
    out = evaluate_batch(net, b)
    (out.mean.sum() + out.value.sum()).backward()
    g1 = {n: p.grad.clone() for n, p in net.named_parameters() if p.grad is not None}
    net.zero_grad()
    fpv, bev = st.stacked(b["env"], b["t"])
    o2 = net(
        {
            "fpv": torch.from_numpy(fpv),
            "bev": torch.from_numpy(bev),
            "velocity": torch.from_numpy(b["velocity"]),
            "goal": torch.from_numpy(b["goal"]),
        }
    )
    (o2.mean.sum() + o2.value.sum()).backward()
    assert g1
    for n, p in net.named_parameters():
        if n in g1:
            torch.testing.assert_close(g1[n], p.grad, rtol=1e-4, atol=1e-6)


def test_bench_encoder_channels_reach_the_model_config(monkeypatch):
    from drlth.errors import ConfigError

    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    seen = []

    def fake_measure(cfg, updates, env_factory=None, model_factory=None):
        seen.append(dict(cfg.model))
        return 1.0

    monkeypatch.setattr(bench, "measure_ours", fake_measure)
    out = bench.run(p.parse_args(["--encoder-channels", "8", "16", "16"]))
    assert seen[-1]["encoder_channels"] == [8, 16, 16]
    assert out["encoder_channels"] == [8, 16, 16]
    out = bench.run(p.parse_args([]))
    assert "encoder_channels" not in seen[-1] and out["encoder_channels"] is None
    with pytest.raises(ConfigError, match="encoder_channels"):
        bench.run(p.parse_args(["--encoder-channels", "8", "0", "16"]))
