"""Perception latency: ERFNet, the BEV network and perception + policy per control step
(batch 1, ONNX Runtime on the CPU).

Measured, each at batch 1 after ``--warmup`` untimed runs:

* ``erfnet_ms_p50 / _p99 / _mean``: ERFNet on one RGB image (84x84 by default) through ONNX
  Runtime, from the uint8 camera image (scaled to [0, 1]) to the uint8 FPV mask (arg-max);
* ``bevnet_ms_*``: the BEV network on one scan of ``--points`` points (28,800 by default: a
  VLP-16's 16 rings at 0.2 deg, every beam returning inside the grid, the worst case) to the
  uint8 BEV map (logit > 0);
* ``step_ms_*``: one control step: both networks, then the policy's ONNX acting step
  (:class:`drlth.deploy.runtime.OnnxActor`: encode the new masks, the 6-frame cache, TG-GAT,
  GHAM, head) on their masks, as the robot runs it.

``*_ms_*`` are wall-clock times (what the targets bound); ``*_cpu_ms_*`` the CPU time of the
calling thread over the same calls (with one intra-op thread ONNX Runtime computes on it),
which moves less when other processes share the cores.

Weights are freshly initialised (seeded) unless ``--erfnet`` / ``--bevnet`` name perception
checkpoints; latency does not depend on their values. The policy is the shipped DRL-TH
(``checkpoints/drlth-town02``) unless ``--policy`` names another. Also reported: the issue-15
targets and whether each is met, the threads, the 1-minute load average and CPU count of the
machine (other work on it moves these figures).

Raw-sensor throughput (issue 15: RGB + point cloud for 64 envs, >= 1,000 env steps/s) comes
from the renderer's own benchmark: :data:`RAW_SENSOR_MODULE`, when it exists, provides
``measure(num_envs: int, steps: int) -> dict`` whose entries are merged into the result under
``raw_sensors_*``; ``run(args, raw_sensors=...)`` takes such a function directly.
"""

from __future__ import annotations

import argparse
import importlib
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
#: The module of the raw-sensor benchmark (the renderer's; absent until it lands).
RAW_SENSOR_MODULE = "drlth.bench.raw_sensors"
#: Issue 15's targets [ms]: result key -> bound on its p99.
TARGETS_MS = {"erfnet_ms_p99": 15.0, "bevnet_ms_p99": 10.0, "step_ms_p99": 30.0}
#: Points of one VLP-16 scan at 0.2 deg azimuth: 16 rings x 1,800 beams.
VLP16_POINTS = 16 * 1800


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``drlth bench perception``."""
    parser.add_argument("--erfnet", default=None, help="ERFNet perception checkpoint")
    parser.add_argument("--bevnet", default=None, help="BEV-network perception checkpoint")
    parser.add_argument(
        "--policy",
        default=str(ROOT / "checkpoints" / "drlth-town02"),
        help="policy checkpoint for the control step (default: the shipped DRL-TH); '' to skip",
    )
    parser.add_argument("--points", type=int, default=VLP16_POINTS, help="points per scan")
    parser.add_argument("--iters", type=int, default=500, help="timed runs per figure")
    parser.add_argument("--warmup", type=int, default=50, help="untimed runs first")
    parser.add_argument("--threads", type=int, default=1, help="ONNX Runtime intra-op threads")
    parser.add_argument("--seed", type=int, default=0, help="seed of weights and inputs")
    parser.add_argument(
        "--raw-envs", type=int, default=64, help="environments of the raw-sensor figure"
    )
    parser.add_argument("--raw-steps", type=int, default=100, help="steps of the raw-sensor figure")


def _stats(prefix: str, times: tuple[list[float], list[float]]) -> dict[str, float]:
    t, c = (np.asarray(x) * 1e3 for x in times)
    return {
        f"{prefix}_ms_p50": float(np.percentile(t, 50)),
        f"{prefix}_ms_p99": float(np.percentile(t, 99)),
        f"{prefix}_ms_mean": float(t.mean()),
        f"{prefix}_cpu_ms_p50": float(np.percentile(c, 50)),
        f"{prefix}_cpu_ms_p99": float(np.percentile(c, 99)),
    }


def _networks(args: argparse.Namespace):
    import torch

    from drlth.perception.bevnet import BevNet
    from drlth.perception.checkpoint import load_network
    from drlth.perception.erfnet import ERFNet
    from drlth.perception.export import export_bevnet, export_erfnet

    torch.manual_seed(args.seed)
    erf = load_network(args.erfnet) if args.erfnet else ERFNet()
    bev = load_network(args.bevnet) if args.bevnet else BevNet()
    return erf.cfg, bev.cfg, export_erfnet(erf.eval()), export_bevnet(bev.eval())


def _scan(rng: np.random.Generator, n: int, half: float) -> np.ndarray:
    pts = np.empty((1, n, 4), np.float32)
    pts[0, :, :2] = rng.uniform(-half, half, (n, 2))
    pts[0, :, 2] = rng.uniform(-1.2, 1.5, n)  # ground 1.2 m below the sensor to 1.5 m above
    pts[0, :, 3] = rng.uniform(0, 1, n)
    return pts


def run(args: argparse.Namespace, raw_sensors: Callable[[int, int], dict] | None = None) -> dict:
    """Run the benchmark; returns the JSON-ready result.

    :param raw_sensors: ``(num_envs, steps) -> dict`` of the raw-sensor benchmark (default:
        :data:`RAW_SENSOR_MODULE`'s ``measure`` when that module exists, else skipped).
    """
    import torch

    from drlth.errors import ConfigError

    if args.iters < 1 or args.warmup < 0 or args.threads < 1 or args.points < 1:
        raise ConfigError("--iters, --threads and --points must be >= 1 and --warmup >= 0")
    torch.set_num_threads(args.threads)
    erf_cfg, bev_cfg, erf_onnx, bev_onnx = _networks(args)
    from drlth.deploy.runtime import open_session

    erf_s = open_session(erf_onnx, args.threads, quiet=True)
    bev_s = open_session(bev_onnx, args.threads, quiet=True)
    rng = np.random.default_rng(args.seed)
    h, w = erf_cfg.image_height, erf_cfg.image_width
    n_in = min(args.warmup + args.iters, 64)
    images = [rng.integers(0, 256, (h, w, 3), dtype=np.uint8) for _ in range(n_in)]
    half = bev_cfg.grid_size * bev_cfg.cell / 2
    scans = [_scan(rng, args.points, half) for _ in range(min(n_in, 8))]
    mask = np.ones((1, args.points), bool)

    def fpv_of(rgb: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(rgb.transpose(2, 0, 1)[None], np.float32) / np.float32(255)
        return erf_s.run(None, {"image": x})[0][0].argmax(axis=0).astype(np.uint8)  # [Y, X]

    def bev_of(pts: np.ndarray) -> np.ndarray:
        return (bev_s.run(None, {"points": pts, "mask": mask})[0][0, 0] > 0).astype(np.uint8)

    def timed(fn: Callable[[int], object]) -> tuple[list[float], list[float]]:
        wall, cpu = [], []
        for k in range(args.warmup + args.iters):
            t0, c0 = time.perf_counter(), time.thread_time()
            fn(k)
            if k >= args.warmup:
                wall.append(time.perf_counter() - t0)
                cpu.append(time.thread_time() - c0)
        return wall, cpu

    result: dict = {}
    result.update(_stats("erfnet", timed(lambda k: fpv_of(images[k % n_in]))))
    result.update(_stats("bevnet", timed(lambda k: bev_of(scans[k % len(scans)]))))
    if args.policy:
        from drlth.deploy.onnx_export import OnnxActor, export_onnx
        from drlth.policies import load_network

        actor = OnnxActor(export_onnx(load_network(args.policy)), num_envs=1, threads=args.threads)
        velocity = np.array([[1.0, 0.1]], np.float32)
        goal = np.array([[10.0, 0.8, 0.6]], np.float32)

        def step(k: int) -> None:
            fpv = fpv_of(images[k % n_in])
            bev = bev_of(scans[k % len(scans)])
            if bev.shape != (64, 64) or fpv.shape != (84, 84):
                raise ConfigError("the control step needs the 84x84 FPV and 64x64 BEV networks")
            actor.step(fpv[None], bev[None], velocity, goal)

        result.update(_stats("step", timed(step)))
    result["targets_ms_p99"] = {k: v for k, v in TARGETS_MS.items() if k in result}
    result["meets_targets"] = {k: result[k] <= v for k, v in TARGETS_MS.items() if k in result}
    raw = raw_sensors or _raw_sensor_bench()
    if raw is not None:
        result.update(
            {f"raw_sensors_{k}": v for k, v in raw(args.raw_envs, args.raw_steps).items()}
        )
    else:
        result["raw_sensors"] = f"not measured: {RAW_SENSOR_MODULE} is not built yet"
    load1, _, _ = os.getloadavg()
    result.update(
        {
            "backend": "onnxruntime",
            "batch": 1,
            "image_size": [h, w],
            "points": args.points,
            "policy": args.policy or None,
            "iters": args.iters,
            "warmup": args.warmup,
            "threads": args.threads,
            "load_avg_1m": round(load1, 2),
            "cpu_count": os.cpu_count(),
        }
    )
    return result


def _raw_sensor_bench() -> Callable[[int, int], dict] | None:
    try:
        mod = importlib.import_module(RAW_SENSOR_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name == RAW_SENSOR_MODULE:
            return None
        raise
    return mod.measure
