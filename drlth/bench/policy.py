"""Policy latency: one incremental acting step at batch 1 (eager PyTorch and/or ONNX Runtime).

Measures the step a robot runs each control period: encode the newest FPV and BEV frame,
roll the frame cache, TG-GAT, GHAM and head. Warm-up steps are excluded. Reports
``latency_ms_p50``, ``latency_ms_p99`` and ``backend`` (the first backend measured), with
``--backend both`` also ``torch_latency_ms_*`` and ``onnxruntime_latency_ms_*``; plus
``params`` and ``macs_per_step`` (multiply-accumulates of convolutions and matrix products).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``drlth bench policy``."""
    parser.add_argument("--model", default="drlth", help="registered model name (default drlth)")
    parser.add_argument(
        "--checkpoint", default=None, help="checkpoint directory (overrides --model)"
    )
    parser.add_argument(
        "--backend", choices=("torch", "onnxruntime", "both"), default="both", help="runtime"
    )
    parser.add_argument("--iters", type=int, default=1000, help="timed steps per backend")
    parser.add_argument("--warmup", type=int, default=100, help="untimed steps first")
    parser.add_argument("--threads", type=int, default=1, help="CPU threads (torch and ORT)")
    parser.add_argument("--seed", type=int, default=0, help="seed of weights and inputs")


def _inputs(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, ...]]:
    """n distinct random acting inputs at batch 1 (binary masks, velocity, goal)."""
    out = []
    for _ in range(n):
        out.append(
            (
                (rng.random((1, 84, 84)) < 0.5).astype(np.uint8),
                (rng.random((1, 64, 64)) < 0.5).astype(np.uint8),
                (rng.random((1, 2)) * [2.0, 2.0] - [0.0, 1.0]).astype(np.float32),
                np.array([[rng.uniform(0, 20), 1.0, 0.0]], np.float32),
            )
        )
    return out


def _percentiles(times_s: list[float]) -> dict[str, float]:
    t = np.asarray(times_s) * 1e3
    return {
        "latency_ms_p50": float(np.percentile(t, 50)),
        "latency_ms_p99": float(np.percentile(t, 99)),
        "latency_ms_mean": float(t.mean()),
    }


def count_macs(model) -> int:
    """Multiply-accumulates of one acting step at batch 1 (conv, linear, matmul; FLOPs / 2)."""
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    cache = model.new_cache(1)
    x = (
        torch.zeros(1, 84, 84, dtype=torch.uint8),
        torch.zeros(1, 64, 64, dtype=torch.uint8),
        torch.zeros(1, 2),
        torch.zeros(1, 3),
    )
    with torch.no_grad():
        model.step(cache, *x)  # fill the cache first
        with FlopCounterMode(display=False) as counter:
            model.step(cache, *x)
    return int(counter.get_total_flops() // 2)


def _time_torch(model, inputs, warmup: int) -> list[float]:
    import torch

    cache = model.new_cache(1)
    tensors = [tuple(torch.from_numpy(a) for a in x) for x in inputs]
    times = []
    with torch.inference_mode():
        for k, x in enumerate(tensors):
            t0 = time.perf_counter()
            out = model.step(cache, *x)
            out.mean.numpy()  # the action as the robot would read it
            if k >= warmup:
                times.append(time.perf_counter() - t0)
    return times


def _time_ort(model, inputs, warmup: int, threads: int) -> list[float]:
    from drlth.deploy.onnx_export import OnnxActor, export_onnx

    actor = OnnxActor(export_onnx(model), num_envs=1, threads=threads)
    times = []
    for k, x in enumerate(inputs):
        t0 = time.perf_counter()
        actor.step(*x)
        if k >= warmup:
            times.append(time.perf_counter() - t0)
    return times


def run(args: argparse.Namespace) -> dict:
    """Run the benchmark; returns the JSON-ready result."""
    import torch

    from drlth.errors import ConfigError
    from drlth.models import build_model
    from drlth.models.checkpoint import load_model

    if args.iters < 1 or args.warmup < 0 or args.threads < 1:
        raise ConfigError("--iters and --threads must be >= 1 and --warmup >= 0")
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)  # weights of a freshly initialised model only
    model = load_model(args.checkpoint) if args.checkpoint else build_model(args.model)
    model.eval()
    rng = np.random.default_rng(args.seed)
    inputs = _inputs(rng, min(args.warmup + args.iters, 256))
    inputs = [inputs[k % len(inputs)] for k in range(args.warmup + args.iters)]
    backends = ("torch", "onnxruntime") if args.backend == "both" else (args.backend,)
    result: dict = {}
    for name in backends:
        if name == "torch":
            times = _time_torch(model, inputs, args.warmup)
        else:
            times = _time_ort(model, inputs, args.warmup, args.threads)
        stats = _percentiles(times)
        if not result:
            result.update(stats)
            result["backend"] = name
        if len(backends) > 1:
            result.update({f"{name}_{k}": v for k, v in stats.items()})
    result.update(
        {
            "model": model.cfg.name,
            "batch": 1,
            "iters": args.iters,
            "warmup": args.warmup,
            "threads": args.threads,
            "params": int(sum(p.numel() for p in model.parameters())),
            "macs_per_step": count_macs(model),
        }
    )
    return result
