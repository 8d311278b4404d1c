"""Navigator step latency: one control tick of the robot runtime at batch 1 (ONNX Runtime).

A tick takes the newest inputs (FPV mask 84 x 84, BEV map 64 x 64, a 360-beam LiDAR scan,
odometry, goal), runs the watchdog, the policy's incremental step in ONNX Runtime (encode
the new frame, the 6-frame cache, TG-GAT, GHAM, head) and the safety layer (stop,
slowdown and approach zones of ``configs/robot/sim.yaml`` on the scan's points). The time
of ``update`` of every input plus ``step`` is measured; the ONNX export and ``--warmup``
ticks are excluded. Reports ``latency_ms_p50``, ``latency_ms_p99``, ``latency_ms_mean``,
``target_ms`` (5 ms with masks in), ``meets_target``, ``backend``, ``providers``.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
TARGET_MS_MASKS = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``drlth bench deploy``."""
    parser.add_argument(
        "--checkpoint",
        default=str(ROOT / "checkpoints" / "drlth-town02"),
        help="checkpoint to export (default: the shipped policy)",
    )
    parser.add_argument("--onnx", default=None, help="an exported .onnx instead (no torch)")
    parser.add_argument("--robot", default=None, help="robot YAML (default configs/robot/sim.yaml)")
    parser.add_argument("--iters", type=int, default=1000, help="timed ticks")
    parser.add_argument("--warmup", type=int, default=100, help="untimed ticks first")
    parser.add_argument("--threads", type=int, default=1, help="ONNX Runtime intra-op threads")
    parser.add_argument("--no-safety", action="store_true", help="time without the safety layer")
    parser.add_argument("--seed", type=int, default=0, help="seed of the inputs")


def _inputs(rng: np.random.Generator, n: int, period: float):
    from drlth.deploy.types import BevMap, FpvMask, Goal, Odometry, Scan

    out = []
    for k in range(n):
        t = k * period
        ranges = rng.uniform(3.0, 15.5, 360).astype(np.float32)  # >= 15: no return
        out.append(
            (
                t,
                [
                    FpvMask(t, (rng.random((84, 84)) < 0.5).astype(np.uint8)),
                    BevMap(t, (rng.random((64, 64)) < 0.5).astype(np.uint8)),
                    Scan(t, ranges, 0.0, 2 * math.pi / 360, 0.0, 15.0),
                    Odometry(t, 0.1 * k, 0.0, 0.0, float(rng.uniform(0, 2)), 0.0),
                    Goal(t, 0.1 * k + 20.0, 3.0),
                ],
            )
        )
    return out


def run(args: argparse.Namespace) -> dict:
    """Run the benchmark; returns the JSON-ready result."""
    from dataclasses import replace

    from drlth.deploy.config import load_robot
    from drlth.deploy.navigator import Navigator, OnnxPolicy
    from drlth.errors import ConfigError

    if args.iters < 1 or args.warmup < 0 or args.threads < 1:
        raise ConfigError("--iters and --threads must be >= 1 and --warmup >= 0")
    robot = load_robot(args.robot or ROOT / "configs" / "robot" / "sim.yaml")
    if args.no_safety:
        robot = replace(robot, safety=replace(robot.safety, enabled=False))
    if args.onnx:
        model = args.onnx
    else:
        from drlth.deploy.onnx_export import export_onnx
        from drlth.policies import load_network

        model = export_onnx(load_network(args.checkpoint))
    policy = OnnxPolicy(model, robot.limits.v_max, robot.limits.w_max, threads=args.threads)
    nav = Navigator(robot, policy)
    rng = np.random.default_rng(args.seed)
    n = args.warmup + args.iters
    pool = _inputs(rng, min(n, 256), robot.policy.period_s)
    times, states = [], {}
    period = robot.policy.period_s
    for k in range(n):
        _, msgs = pool[k % len(pool)]
        t = k * period
        msgs = [replace(m, stamp=t) for m in msgs]  # a fresh stamp every tick
        t0 = time.perf_counter()
        for m in msgs:
            nav.update(m)
        cmd = nav.step(t)
        dt = time.perf_counter() - t0
        if k >= args.warmup:
            times.append(dt)
            states[cmd.state.value] = states.get(cmd.state.value, 0) + 1
    ms = np.asarray(times) * 1e3
    p99 = float(np.percentile(ms, 99))
    return {
        "latency_ms_p50": float(np.percentile(ms, 50)),
        "latency_ms_p99": p99,
        "latency_ms_mean": float(ms.mean()),
        "target_ms": TARGET_MS_MASKS,
        "meets_target": p99 <= TARGET_MS_MASKS,
        "backend": "onnxruntime",
        "providers": policy.providers,
        "perception": "masks",
        "safety": robot.safety.enabled,
        "states": states,
        "batch": 1,
        "iters": args.iters,
        "warmup": args.warmup,
        "threads": args.threads,
    }
