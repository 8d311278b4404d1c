"""Learning curves of our PPO and Stable-Baselines3's on a small task, over 3 seeds (a script).

The task is tests/rl/fakes.py's ``FakeNavVecEnv`` (drive a unicycle to a goal 1-2.5 m
away; frames encode the goal bearing and distance; 20-step limit) with ``TinyNet``;
SB3 sees 6-frame stacks of the same env (:class:`StackedFakeVecEnv`), our PPO single
frames. Same hyperparameters (the paper's, 4 envs x 128 steps, 4 epochs).

Run from the repository root::

    .venv/bin/python tools/sb3_curves.py --steps 30720 --out runs/sb3_curves

It writes ``curves.csv`` (algo, seed, env steps, mean return of the episodes finished
in each 512-step window) and ``docs/figures/train_vs_sb3_small.png``.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.rl.fakes

from drlth.config import load_dataclass  # noqa: E402
from drlth.history import FrameHistory  # noqa: E402
from drlth.rl.config import TrainConfig  # noqa: E402
from drlth.rl.trainer import Trainer  # noqa: E402
from tests.rl.fakes import FakeNavVecEnv, TinyNet, fake_env_factory, tiny_model_factory  # noqa: E402

T = 6
MAX_STEPS = 20


class StackedFakeVecEnv:
    """``FakeNavVecEnv`` with 6-frame stacks (padding repeats the first frame)."""

    def __init__(self, num_envs: int, seed: int) -> None:
        self.env = FakeNavVecEnv(num_envs=num_envs, seed=seed, max_steps=MAX_STEPS)
        self.num_envs = num_envs
        self.single_observation_space = gym.spaces.Dict(
            {
                "fpv": gym.spaces.Box(0, 1, (T, 84, 84), np.uint8),
                "bev": gym.spaces.Box(0, 1, (T, 64, 64), np.uint8),
                "velocity": gym.spaces.Box(-np.inf, np.inf, (2,), np.float32),
                "goal": gym.spaces.Box(-np.inf, np.inf, (3,), np.float32),
            }
        )
        self.single_action_space = gym.spaces.Box(
            np.array([0, -1], np.float32), np.array([2, 1], np.float32)
        )
        self.hist = {k: FrameHistory(T) for k in ("fpv", "bev")}

    def _stack(self, obs, new):
        out = dict(obs)
        for k, h in self.hist.items():
            out[k] = h.push(obs[k][:, 0], new)
        return out

    def reset(self, seed=None):
        obs, info = self.env.reset(seed=seed)
        for h in self.hist.values():
            h.window = None
        return self._stack(obs, None), info

    def step(self, action):
        obs, rew, term, trunc, info = self.env.step(action)
        done = np.asarray(term) | np.asarray(trunc)
        if done.any():
            fo = info["final_obs"]
            final = dict(fo)
            for k, h in self.hist.items():
                final[k] = np.concatenate([h.window[:, 1:], fo[k]], axis=1)
            info = dict(info, final_obs=final)
        return self._stack(obs, done), rew, term, trunc, info

    def close(self):
        pass


def _cfg(seed: int, steps: int) -> TrainConfig:
    return load_dataclass(
        TrainConfig,
        {
            "seed": seed,
            "total_timesteps": steps,
            "num_envs": 4,
            "model": {"name": "tiny"},
            "ppo": {"n_steps": 128, "n_epochs": 4, "chunk_len": 32},
            "curriculum": {"stages": ["fake"]},
            "checkpoint_every": 10**6,
            "torch_threads": 1,
            "log": {"csv": False, "tensorboard": False, "progress_bar": False},
            "env_kwargs": {"max_steps": MAX_STEPS},
        },
    )


def run_ours(seed: int, steps: int, out: Path) -> list[tuple[int, float]]:
    """(env steps, mean episode return) after each update of our PPO."""
    tr = Trainer(_cfg(seed, steps), out / f"ours-{seed}", fake_env_factory, tiny_model_factory)
    tr._open_stage(reset_seed=seed)
    rows = []
    while tr.global_step < steps:
        r = tr.train_update()
        rows.append((tr.global_step, r["return_mean"]))
    tr.close()
    return rows


def run_sb3(seed: int, steps: int) -> list[tuple[int, float]]:
    """(env steps, mean episode return) after each rollout of SB3's PPO."""
    from stable_baselines3.common.callbacks import BaseCallback

    from drlth.rl.sb3 import SB3VecAdapter, make_sb3_ppo

    cfg = _cfg(seed, steps)
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        net = TinyNet()
    rows: list[tuple[int, float]] = []

    class Rec(BaseCallback):
        def __init__(self):
            super().__init__()
            self.ret = np.zeros(cfg.num_envs)
            self.done_returns: list[float] = []

        def _on_step(self) -> bool:
            self.ret += self.locals["rewards"]
            for i, d in enumerate(self.locals["dones"]):
                if d:
                    self.done_returns.append(float(self.ret[i]))
                    self.ret[i] = 0.0
            return True

        def _on_rollout_end(self) -> None:
            m = float(np.mean(self.done_returns)) if self.done_returns else float("nan")
            rows.append((self.num_timesteps, m))
            self.done_returns = []

    algo = make_sb3_ppo(
        SB3VecAdapter(StackedFakeVecEnv(cfg.num_envs, seed), seed=seed), net, cfg.ppo, seed
    )
    algo.learn(steps, callback=Rec())
    return rows


def main(argv=None) -> int:
    """Run both algorithms for 3 seeds, write the CSV and the figure."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=30720)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--out", default="runs/sb3_curves")
    ap.add_argument("--png", default="docs/figures/train_vs_sb3_small.png")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    table = []
    for seed in a.seeds:
        for algo, fn in (("ours", lambda s: run_ours(s, a.steps, out)), ("sb3", run_sb3)):
            for step, ret in fn(seed) if algo == "ours" else fn(seed, a.steps):
                table.append((algo, seed, step, ret))
            print(algo, seed, "last returns", [round(r[3], 2) for r in table[-5:]], flush=True)
    with open(out / "curves.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["algo", "seed", "env_steps", "return_mean"])
        w.writerows(table)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for i, algo in enumerate(("ours", "sb3")):
        per_seed = []
        for seed in a.seeds:
            rows = [(s, r) for al, sd, s, r in table if al == algo and sd == seed]
            x = np.array([s for s, _ in rows])
            y = np.array([r for _, r in rows])
            ax.plot(x, y, color=f"C{i}", alpha=0.25, lw=1)
            per_seed.append(np.interp(np.arange(512, a.steps + 1, 512), x, y))
        grid = np.arange(512, a.steps + 1, 512)
        ax.plot(grid, np.mean(per_seed, 0), color=f"C{i}", lw=2, label=f"{algo} (mean of 3)")
        last = [np.nanmean(p[-5:]) for p in per_seed]
        print(f"{algo}: mean return over the last 5 points per seed {np.round(last, 3)}")
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode return")
    ax.set_title("Small task (FakeNavVecEnv + TinyNet): ours vs SB3 PPO, 3 seeds")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    Path(a.png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.png, dpi=110)
    print(a.png)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
