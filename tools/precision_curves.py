"""Learning curves of our PPO with float32 and with bfloat16 encoders, 3 seeds (a script).

The task is tests/rl/fakes.py's ``FakeNavVecEnv`` (drive a unicycle to a goal 1-2.5 m away;
frames encode the goal bearing and distance; 20-step limit) learned by a narrow DRL-TH
network (the paper's CNN encoders, feature width 32) with the paper's PPO hyperparameters
(4 envs x 128 steps, 4 epochs). Only ``TrainConfig.precision`` differs between the runs.

Run from the repository root::

    .venv/bin/python tools/precision_curves.py --steps 15360 --out runs/precision_curves

It prints the mean return of the last 5 updates per seed and writes ``curves.csv``.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.rl.fakes

from drlth.config import load_dataclass  # noqa: E402
from drlth.rl.config import TrainConfig  # noqa: E402
from drlth.rl.trainer import Trainer, default_model_factory  # noqa: E402
from tests.rl.fakes import fake_env_factory  # noqa: E402

MODEL = {"name": "drlth", "feature_dim": 32, "fusion_hidden": 32, "latent_dim": 32}


def run(precision: str, seed: int, steps: int, out: Path) -> tuple[list[tuple[int, float]], float]:
    """(env steps, mean episode return) after each update, and the wall time [s]."""
    cfg = load_dataclass(
        TrainConfig,
        {
            "seed": seed,
            "total_timesteps": steps,
            "num_envs": 4,
            "model": MODEL,
            "ppo": {"n_steps": 128, "n_epochs": 4, "chunk_len": 32},
            "curriculum": {"stages": ["fake"]},
            "checkpoint_every": 10**6,
            "torch_threads": 1,
            "precision": precision,
            "log": {"csv": False, "tensorboard": False, "progress_bar": False},
            "env_kwargs": {"max_steps": 20},
        },
    )
    tr = Trainer(cfg, out / f"{precision}-{seed}", fake_env_factory, default_model_factory)
    tr._open_stage(reset_seed=seed)
    rows = []
    t0 = time.perf_counter()
    while tr.global_step < steps:
        r = tr.train_update()
        rows.append((tr.global_step, r["return_mean"]))
    tr.close()
    return rows, time.perf_counter() - t0


def main(argv=None) -> int:
    """Run both precisions for each seed; print and write the curves."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=15360)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--out", default="runs/precision_curves")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    table = []
    for seed in a.seeds:
        for precision in ("fp32", "bf16"):
            rows, wall = run(precision, seed, a.steps, out)
            table += [(precision, seed, s, r) for s, r in rows]
            first = np.nanmean([r for _, r in rows[:5]])
            last = np.nanmean([r for _, r in rows[-5:]])
            print(f"{precision} seed {seed}: return first 5 updates {first:.3f}, last 5 "
                  f"{last:.3f}, wall {wall:.0f} s", flush=True)  # fmt: skip
    with open(out / "curves.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["precision", "seed", "env_steps", "return_mean"])
        w.writerows(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
