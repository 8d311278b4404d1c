"""Env steps per second of the whole PPO loop (collect + GAE + update) with the DRL-TH network.

``drlth bench train --json [--vs-sb3]`` measures our frame-aware PPO on
``DRLTH/Town02-Task2-v0`` and, with ``--vs-sb3``, Stable-Baselines3's PPO wrapping
the same network as a features extractor on 6-frame stacks, with the same
hyperparameters, in the same run. Compile / warm-up time is excluded: one
rollout + update of each runs before the clock starts.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np


def add_arguments(parser) -> None:
    """Options of ``drlth bench train``."""
    parser.add_argument("--env", default="DRLTH/Town02-Task2-v0", help="env id")
    parser.add_argument(
        "--num-envs", type=int, default=8, help="envs stepped together (the shipped recipe's 8)"
    )
    parser.add_argument("--n-steps", type=int, default=128, help="rollout length per env")
    parser.add_argument("--updates", type=int, default=2, help="timed updates")
    parser.add_argument("--epochs", type=int, default=4)
    parser.add_argument("--model", default="drlth", help="model registry name")
    parser.add_argument(
        "--encoder-channels",
        type=int,
        nargs=3,
        metavar="C",
        help="output channels of the frame encoders' three convolutions "
        "(model.encoder_channels; default: the model's)",
    )
    parser.add_argument("--vs-sb3", action="store_true", help="also time SB3's PPO")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--threads", type=int, default=1, help="torch threads of the update (0: torch default)"
    )
    parser.add_argument(
        "--collect-threads",
        type=int,
        default=1,
        help="torch threads while collecting (0: same as the update)",
    )
    parser.add_argument("--chunk-len", type=int, default=32, help="frame-aware chunk length")
    parser.add_argument(
        "--precision",
        choices=("fp32", "bf16"),
        default="fp32",
        help="precision of the frame encoders, for both trainers (TrainConfig.precision)",
    )


def _model_cfg(args) -> dict[str, Any]:
    model: dict[str, Any] = {"name": args.model}
    if args.encoder_channels is not None:
        model["encoder_channels"] = list(args.encoder_channels)
    return model


def _train_cfg(args):
    from drlth.config import load_dataclass
    from drlth.rl.config import TrainConfig

    return load_dataclass(
        TrainConfig,
        {
            "seed": args.seed,
            "num_envs": args.num_envs,
            "total_timesteps": 10**9,
            "model": _model_cfg(args),
            "ppo": {
                "n_steps": args.n_steps,
                "n_epochs": args.epochs,
                "chunk_len": args.chunk_len,
            },
            "curriculum": {"stages": [args.env]},
            "torch_threads": args.threads,
            "collect_threads": args.collect_threads,
            "precision": args.precision,
            "log": {"csv": False, "tensorboard": False, "progress_bar": False},
        },
    )


def measure_ours(cfg, updates: int, env_factory=None, model_factory=None) -> float:
    """Env steps/s of :class:`~drlth.rl.trainer.Trainer` updates (after one warm-up)."""
    from drlth.rl.trainer import Trainer

    tr = Trainer(cfg, "/nonexistent-bench-run", env_factory, model_factory)
    tr._open_stage(reset_seed=cfg.seed)
    try:
        tr.train_update()  # warm-up: numba compile, allocator
        t0 = time.perf_counter()
        for _ in range(updates):
            tr.train_update()
        dt = time.perf_counter() - t0
    finally:
        tr.close()
    return updates * cfg.num_envs * cfg.ppo.n_steps / dt


def measure_sb3(cfg, updates: int, env_factory=None, model_factory=None) -> float:
    """Env steps/s of SB3's PPO on 6-frame stacks with the same network (after a warm-up)."""
    import torch

    from drlth.rl.sb3 import SB3VecAdapter, make_sb3_ppo
    from drlth.rl.trainer import default_env_factory, default_model_factory

    env_factory = env_factory or default_env_factory
    model_factory = model_factory or default_model_factory
    venv = env_factory(
        cfg.curriculum.stages[0], cfg.num_envs, cfg.seed, history=cfg.history, **cfg.env_kwargs
    )
    with torch.random.fork_rng():
        torch.manual_seed(cfg.seed)
        net = model_factory(dict(cfg.model))
    if cfg.precision != "fp32":
        from drlth.models.encoders import set_encoder_precision

        set_encoder_precision(net, cfg.precision)
    algo = make_sb3_ppo(SB3VecAdapter(venv, seed=cfg.seed), net, cfg.ppo, cfg.seed)
    batch = cfg.num_envs * cfg.ppo.n_steps
    algo.learn(batch)  # warm-up
    t0 = time.perf_counter()
    algo.learn(updates * batch, reset_num_timesteps=False)
    dt = time.perf_counter() - t0
    venv.close()
    return updates * batch / dt


def run(args) -> dict[str, Any]:
    """Handler: returns ``env_steps_per_s`` (and the SB3 figures with ``--vs-sb3``)."""
    import torch

    from drlth.sim import set_numba_threads

    cfg = _train_cfg(args)
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    if cfg.sim_threads:
        set_numba_threads(cfg.sim_threads)  # both loops step the simulator on this thread
    result: dict[str, Any] = {
        "env_id": args.env,
        "model": args.model,
        "encoder_channels": args.encoder_channels,
        "num_envs": args.num_envs,
        "n_steps": args.n_steps,
        "n_epochs": args.epochs,
        "minibatch_size": cfg.ppo.minibatch_size,
        "torch_threads": torch.get_num_threads(),
        "collect_threads": cfg.collect_threads,
        "sim_threads": cfg.sim_threads,
        "chunk_len": cfg.ppo.chunk_len,
        "precision": cfg.precision,
    }
    result["env_steps_per_s"] = round(measure_ours(cfg, args.updates), 1)
    if args.vs_sb3:
        sb3 = measure_sb3(cfg, args.updates)
        result["sb3_env_steps_per_s"] = round(sb3, 1)
        result["ratio_vs_sb3"] = round(result["env_steps_per_s"] / sb3, 2) if sb3 else float(np.nan)
    return result
