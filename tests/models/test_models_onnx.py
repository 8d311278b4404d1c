"""ONNX export of the acting step: ONNX Runtime == PyTorch; the export CLI; the latency bench."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
import torch

from drlth.deploy.onnx_export import ActingStep, OnnxActor, export_onnx
from drlth.models import build_model

ort = pytest.importorskip("onnxruntime")


@pytest.fixture(scope="module")
def exported():
    torch.manual_seed(11)  # parameter init only
    model = build_model("drlth").eval()
    with torch.no_grad():  # a trained-like actor: means spread over the whole action box
        torch.nn.init.normal_(model.head.actor.weight, std=0.3)
    return model, export_onnx(model)


def acting_inputs(model, n: int, seed: int) -> dict[str, np.ndarray]:
    """n random and edge-case acting inputs (one batch): masks of every density incl. all
    zeros / all ones, caches of real (similar) frame embeddings, random vectors and zeros,
    velocities at the bounds, goals at distance 0 and far away, random resets."""
    rng = np.random.default_rng(seed)
    dens = rng.random((n, 1, 1))
    fpv = (rng.random((n, 84, 84)) < dens).astype(np.uint8)
    bev = (rng.random((n, 64, 64)) < dens).astype(np.uint8)
    fpv[:20], bev[:20] = 0, 0
    fpv[20:40], bev[20:40] = 1, 1
    fpv[40:60], bev[40:60] = 1, 0
    t, f = model.cfg.history, model.cfg.feature_dim
    # caches from encoded frames similar to the new one (edges in the graph), then others
    flips_r = rng.random((n, t, 84, 84)) < 0.02
    flips_l = rng.random((n, t, 64, 64)) < 0.02
    with torch.no_grad():
        fr, fl = model.encode(
            torch.from_numpy(fpv[:, None] ^ flips_r).flatten(0, 1),
            torch.from_numpy(bev[:, None] ^ flips_l).flatten(0, 1),
        )
    fr_cache = fr.view(n, t, f).numpy().copy()
    fl_cache = fl.view(n, t, f).numpy().copy()
    k = n // 2
    fr_cache[k:] = rng.normal(0.0, 1.0, (n - k, t, f))
    fl_cache[k:] = rng.normal(0.0, 1.0, (n - k, t, f))
    fr_cache[k : k + 20], fl_cache[k : k + 20] = 0.0, 0.0
    vel = np.stack([rng.uniform(0, 2, n), rng.uniform(-1, 1, n)], -1)
    vel[:10] = [0.0, -1.0]
    vel[10:20] = [2.0, 1.0]
    bearing = rng.uniform(-np.pi, np.pi, n)
    dist = rng.uniform(0, 50, n)
    dist[:15] = 0.0
    dist[15:25] = 300.0
    goal = np.stack([dist, np.cos(bearing), np.sin(bearing)], -1)
    reset = rng.random(n) < 0.3
    reset[:5] = True
    return {
        "fpv": fpv,
        "bev": bev,
        "fr_cache": fr_cache.astype(np.float32),
        "fl_cache": fl_cache.astype(np.float32),
        "velocity": vel.astype(np.float32),
        "goal": goal.astype(np.float32),
        "reset": reset,
    }


def test_onnx_equals_pytorch_on_1000_inputs(exported):
    model, data = exported
    feed = acting_inputs(model, 1000, seed=0)
    session = ort.InferenceSession(data, providers=["CPUExecutionProvider"])
    got = session.run(None, feed)
    with torch.no_grad():
        want = ActingStep(model)(*(torch.from_numpy(feed[k]) for k in feed))
    want = [w.numpy() for w in want]
    # The edge test cos > tau is a step: a cosine within 1e-4 of tau may flip between two
    # correct float implementations; such samples (if any) are left out and counted.
    tau = model.cfg.edge_threshold
    near = np.zeros(1000, bool)
    for win in (want[2], want[3]):
        xn = win / np.maximum(np.linalg.norm(win, axis=-1, keepdims=True), 1e-8)
        cos = xn @ xn.transpose(0, 2, 1)
        near |= (np.abs(cos - tau) < 1e-4).any(axis=(1, 2))
    assert near.sum() <= 10
    keep = ~near
    for g, w, name in zip(got, want, ("mean", "value", "fr_cache_out", "fl_cache_out")):
        assert g.shape == w.shape, name
        np.testing.assert_allclose(g[keep], w[keep], atol=1e-5, rtol=0, err_msg=name)
    assert np.ptp(want[0][:, 0]) > 0.5 and np.ptp(want[0][:, 1]) > 0.5  # outputs vary
    # the set exercised the graph: many samples with edges besides the self-loops
    xn = want[3] / np.maximum(np.linalg.norm(want[3], axis=-1, keepdims=True), 1e-8)
    edges = ((xn @ xn.transpose(0, 2, 1)) > tau).sum(axis=(1, 2)) - 6
    assert (edges > 0).mean() > 0.3


def test_onnx_actor_matches_frame_cache_over_an_episode(exported):
    model, data = exported
    actor = OnnxActor(data, num_envs=2)
    cache = model.new_cache(2)
    rng = np.random.default_rng(3)
    base_r = rng.random((2, 84, 84)) < 0.5
    base_l = rng.random((2, 64, 64)) < 0.5
    for k in range(8):
        fpv = (base_r ^ (rng.random((2, 84, 84)) < 0.02)).astype(np.uint8)
        bev = (base_l ^ (rng.random((2, 64, 64)) < 0.02)).astype(np.uint8)
        vel = rng.random((2, 2)).astype(np.float32)
        goal = rng.random((2, 3)).astype(np.float32)
        reset = np.array([k == 5, False])
        mean, value = actor.step(fpv, bev, vel, goal, reset)
        with torch.no_grad():
            out = model.step(cache, *(torch.from_numpy(a) for a in (fpv, bev, vel, goal, reset)))
        np.testing.assert_allclose(mean, out.mean.numpy(), atol=1e-5)
        np.testing.assert_allclose(value, out.value.numpy(), atol=1e-5)
        np.testing.assert_allclose(actor.fr, cache.fr.numpy(), atol=1e-5)


def test_onnx_actor_rejects_bad_inputs(exported):
    from drlth.errors import SensorDataError

    actor = OnnxActor(exported[1], num_envs=1)
    z = np.zeros
    with pytest.raises(SensorDataError, match="expected fpv"):
        actor.step(z((1, 64, 64), np.uint8), z((1, 64, 64), np.uint8), z((1, 2)), z((1, 3)))
    with pytest.raises(SensorDataError, match="NaN"):
        actor.step(z((1, 84, 84), np.uint8), z((1, 64, 64), np.uint8), [[np.nan, 0]], z((1, 3)))


def test_export_cli_writes_a_runnable_model(tmp_path, capsys):
    from drlth.cli.main import main

    out = tmp_path / "m.onnx"
    assert main(["export", "--model", "drl-t", "--out", str(out)]) == 0
    assert "|ORT - torch|" in capsys.readouterr().out
    sess = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    assert [i.name for i in sess.get_inputs()][:2] == ["fpv", "bev"]
    assert main(["export", "--out", str(out)]) == 2  # neither --model nor --checkpoint


def test_bench_policy_reports_both_backends():
    from drlth.bench import policy

    parser = argparse.ArgumentParser()
    parser.add_argument("--json", action="store_true")
    policy.add_arguments(parser)
    args = parser.parse_args(["--iters", "30", "--warmup", "5", "--backend", "both"])
    res = policy.run(args)
    json.dumps(res)
    assert res["backend"] == "torch"
    for key in ("latency_ms_p50", "latency_ms_p99", "onnxruntime_latency_ms_p99"):
        assert res[key] > 0
    assert res["latency_ms_p50"] <= res["latency_ms_p99"]
    n_params = sum(p.numel() for p in build_model("drlth").parameters())
    assert res["params"] == n_params
    # MACs: the two encoders alone (hand-counted) are a lower bound of the step
    fpv_macs = 20 * 20 * 16 * 64 + 9 * 9 * 32 * 16 * 16 + 7 * 7 * 32 * 32 * 9 + 1568 * 256
    bev_macs = 32 * 32 * 16 * 25 + 16 * 16 * 32 * 16 * 9 + 8 * 8 * 32 * 32 * 9 + 2048 * 256
    assert fpv_macs + bev_macs < res["macs_per_step"] < 2 * (fpv_macs + bev_macs)
