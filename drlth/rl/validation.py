"""Deterministic validation episodes for the curriculum's promotion rule (*decision*).

The policy acts with its mean action (as in evaluation, ``drlth eval``) on episodes seeded
from the validation range (990,000-999,999, :func:`drlth.seeds.tuning_seeds`), never
the training or the held-out evaluation seeds. Episodes run in waves of a VectorEnv: wave
``k`` resets env ``e`` with seed ``seeds[k E + e]`` (a DRL-TH VectorEnv reset with seed ``s``
seeds env ``e`` with ``s + e``, the episode a single env reset with that seed plays), and each
env's first episode is the one counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from drlth.history import FrameHistory
from drlth.rl.ppo import action_bounds, torch_threads
from drlth.rl.vecinfo import final_info_value

__all__ = ["ValidationResult", "validate"]

#: Safety cap on the control steps of one wave (the env's time limit ends episodes first).
MAX_WAVE_STEPS = 100_000


@dataclass
class ValidationResult:
    """Outcome of :func:`validate`."""

    success_rate: float
    episodes: int
    outcomes: list[str]
    steps: int
    """Env steps spent (all envs, including those whose counted episode had ended)."""


def _device(model: torch.nn.Module) -> torch.device:
    p = next(model.parameters(), None)
    return p.device if p is not None else torch.device("cpu")


def validate(
    make_env,
    model: torch.nn.Module,
    seeds: list[int],
    num_envs: int,
    history: int,
    threads: int = 0,
) -> ValidationResult:
    """Run one deterministic episode per seed with ``model``'s mean action.

    :param make_env: ``(num_envs, seed) -> VectorEnv`` (history 1, same-step autoreset).
    :param seeds: consecutive episode seeds, e.g. ``tuning_seeds(20)``.
    :param num_envs: envs per wave (capped at ``len(seeds)``).
    :param history: T of the model's windows.
    """
    n = len(seeds)
    E = max(1, min(num_envs, n))
    env = make_env(E, seeds[0])
    low, high = action_bounds(env)
    device = _device(model)
    was_training = model.training
    model.eval()
    outcomes: list[str] = []
    successes = 0
    steps = 0
    try:
        with torch_threads(threads), torch.inference_mode():
            for start in range(0, n, E):
                count = min(E, n - start)  # envs whose first episode counts in this wave
                obs, _ = env.reset(seed=int(seeds[start]))
                fr_hist, fl_hist = FrameHistory(history), FrameHistory(history)
                new_ep = np.ones(E, bool)
                pending = np.zeros(E, bool)
                pending[:count] = True
                for _ in range(MAX_WAVE_STEPS):
                    fpv = torch.from_numpy(np.ascontiguousarray(obs["fpv"][:, -1])).to(device)
                    bev = torch.from_numpy(np.ascontiguousarray(obs["bev"][:, -1])).to(device)
                    fr, fl = model.encode(fpv, bev)
                    out = model.forward_features(
                        fr_hist.push(fr, new_ep),
                        fl_hist.push(fl, new_ep),
                        torch.from_numpy(obs["velocity"]).to(device),
                        torch.from_numpy(obs["goal"]).to(device),
                    )
                    action = np.clip(out.mean.float().cpu().numpy(), low, high)
                    obs, _r, term, trunc, info = env.step(action)
                    steps += E
                    done = np.asarray(term, bool) | np.asarray(trunc, bool)
                    rows = np.flatnonzero(done & pending)
                    if rows.size:
                        succ = final_info_value(info, "is_success", rows, False).astype(bool)
                        outc = final_info_value(info, "outcome", rows, "")
                        successes += int(succ.sum())
                        outcomes += [str(o) for o in outc]
                        pending[rows] = False
                    new_ep = done
                    if not pending.any():
                        break
    finally:
        env.close()
        model.train(was_training)
    return ValidationResult(successes / n, n, outcomes, steps)
