"""Navigator step latency: one control tick of the robot runtime at batch 1 (ONNX Runtime).

A tick takes the newest inputs (FPV mask 84 x 84, BEV map 64 x 64, a 360-beam LiDAR scan,
odometry, goal), runs the watchdog, the policy's incremental step in ONNX Runtime (encode
the new frame, the 6-frame cache, TG-GAT, GHAM, head) and the safety layer (stop,
slowdown and approach zones of ``configs/robot/sim.yaml`` on the scan's points). The time
of ``update`` of every input plus ``step`` is measured; the ONNX export and ``--warmup``
ticks are excluded. Reports ``latency_ms_p50``, ``latency_ms_p99``, ``latency_ms_mean``,
``target_ms`` (5 ms with masks in), ``meets_target``, ``backend``, ``providers``.

``--perception learned`` times the tick with learned perception in (target 35 ms): an RGB
image (``--image-size``, 84 x 84 by default) through ERFNet and a LiDAR cloud of
``--points`` points (28,800 by default: a VLP-16's 16 rings at 0.2 deg, every beam
returning inside the BEV grid, the worst case) through the BEV network replace the two
masks; the cloud also feeds the safety layer. The networks are freshly initialised
(seeded: latency does not depend on the weights) unless ``--erfnet`` / ``--bevnet`` name
exported ``.onnx`` files. ``*_cpu_ms_*`` is the CPU time of the calling thread over the
same ticks (ONNX Runtime computes on it with one intra-op thread), which moves less when
other processes share the cores; ``load_avg_1min`` says how busy the machine was.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
TARGET_MS_MASKS = 5.0
TARGET_MS_LEARNED = 35.0
CLOUD = "sensor_msgs/msg/PointCloud2"
#: Points of one VLP-16 scan at 0.2 deg azimuth: 16 rings x 1,800 beams.
VLP16_POINTS = 16 * 1800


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
    parser.add_argument(
        "--perception",
        choices=("masks", "learned"),
        default="masks",
        help="masks in (default), or camera images and point clouds through the networks",
    )
    parser.add_argument("--erfnet", default=None, help="exported ERFNet .onnx (learned)")
    parser.add_argument("--bevnet", default=None, help="exported BEV-network .onnx (learned)")
    parser.add_argument("--points", type=int, default=VLP16_POINTS, help="points per cloud")
    parser.add_argument("--image-size", type=int, nargs=2, default=(84, 84), metavar=("H", "W"))


def _learned_inputs(rng: np.random.Generator, n: int, period: float, points: int, hw):
    from drlth.deploy.types import CameraImage, Goal, Odometry, PointCloud

    out = []
    for k in range(n):
        t = k * period
        pts = np.empty((points, 3), np.float32)
        pts[:, 0] = rng.uniform(-15.0, 15.0, points)
        pts[:, 1] = rng.uniform(-15.0, 15.0, points)
        pts[:, 2] = rng.uniform(0.0, 2.0, points)
        out.append(
            (
                t,
                [
                    CameraImage(t, rng.integers(0, 256, (*hw, 3), dtype=np.uint8)),
                    PointCloud(t, pts, rng.uniform(0, 1, points).astype(np.float32)),
                    Odometry(t, 0.1 * k, 0.0, 0.0, float(rng.uniform(0, 2)), 0.0),
                    Goal(t, 0.1 * k + 20.0, 3.0),
                ],
            )
        )
    return out


def _networks(args: argparse.Namespace, threads: int):
    """ERFNet and the BEV network as ONNX Runtime callables (fresh, seeded, or the files)."""
    from drlth.deploy.perception import OnnxBevnet, OnnxErfnet

    if args.erfnet and args.bevnet:
        return OnnxErfnet(args.erfnet, threads), OnnxBevnet(args.bevnet, threads)
    import torch

    from drlth.perception.bevnet import BevNet
    from drlth.perception.erfnet import ERFNet
    from drlth.perception.export import export_bevnet, export_erfnet

    torch.manual_seed(args.seed)
    erf = args.erfnet or export_erfnet(ERFNet().eval())
    bev = args.bevnet or export_bevnet(BevNet().eval())
    return OnnxErfnet(erf, threads), OnnxBevnet(bev, threads)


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

    if args.iters < 1 or args.warmup < 0 or args.threads < 1 or args.points < 1:
        raise ConfigError("--iters, --threads and --points must be >= 1 and --warmup >= 0")
    if min(args.image_size) < 1:
        raise ConfigError("--image-size must be two positive integers")
    learned = args.perception == "learned"
    robot = load_robot(args.robot or ROOT / "configs" / "robot" / "sim.yaml")
    if args.no_safety:
        robot = replace(robot, safety=replace(robot.safety, enabled=False))
    erfnet = bevnet = None
    if learned:
        from drlth.deploy.config import Topic

        erfnet, bevnet = _networks(args, args.threads)
        robot = replace(
            robot,
            topics=replace(robot.topics, scan=Topic(robot.topics.scan.name, CLOUD)),
            # the networks are handed to the Navigator; the paths only mark them present
            policy=replace(robot.policy, perception="learned", erfnet="-", bevnet="-"),
        )
    if args.onnx:
        model = args.onnx
    else:
        from drlth.deploy.onnx_export import export_onnx
        from drlth.policies import load_network

        model = export_onnx(load_network(args.checkpoint))
    policy = OnnxPolicy(model, robot.limits.v_max, robot.limits.w_max, threads=args.threads)
    nav = Navigator(robot, policy, erfnet=erfnet, bevnet=bevnet)
    rng = np.random.default_rng(args.seed)
    n = args.warmup + args.iters
    if learned:
        hw = tuple(args.image_size)
        pool = _learned_inputs(rng, min(n, 32), robot.policy.period_s, args.points, hw)
    else:
        pool = _inputs(rng, min(n, 256), robot.policy.period_s)
    times, cpu, states = [], [], {}
    period = robot.policy.period_s
    for k in range(n):
        _, msgs = pool[k % len(pool)]
        t = k * period
        msgs = [replace(m, stamp=t) for m in msgs]  # a fresh stamp every tick
        t0, c0 = time.perf_counter(), time.thread_time()
        for m in msgs:
            nav.update(m)
        cmd = nav.step(t)
        dt, dc = time.perf_counter() - t0, time.thread_time() - c0
        if k >= args.warmup:
            times.append(dt)
            cpu.append(dc)
            states[cmd.state.value] = states.get(cmd.state.value, 0) + 1
    ms = np.asarray(times) * 1e3
    cpu_ms = np.asarray(cpu) * 1e3
    p99 = float(np.percentile(ms, 99))
    target = TARGET_MS_LEARNED if learned else TARGET_MS_MASKS
    return {
        "latency_ms_p50": float(np.percentile(ms, 50)),
        "latency_ms_p99": p99,
        "latency_ms_mean": float(ms.mean()),
        "latency_cpu_ms_p50": float(np.percentile(cpu_ms, 50)),
        "latency_cpu_ms_p99": float(np.percentile(cpu_ms, 99)),
        "target_ms": target,
        "meets_target": p99 <= target,
        "backend": "onnxruntime",
        "providers": policy.providers,
        "perception": args.perception,
        "points": args.points if learned else None,
        "image_size": list(args.image_size) if learned else None,
        "load_avg_1min": os.getloadavg()[0],
        "cpus": os.cpu_count(),
        "safety": robot.safety.enabled,
        "states": states,
        "batch": 1,
        "iters": args.iters,
        "warmup": args.warmup,
        "threads": args.threads,
    }
