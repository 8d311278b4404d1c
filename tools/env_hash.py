"""A seeded SHA-256 of environment rollouts: one hash per case, to show that a
refactoring of the simulator changes no result bit.

Each case is a seeded :func:`drlth.envs.make_vec` of a registered id (with optional
keyword overrides) stepped ``--steps`` times with a seeded action sequence: even envs
steer towards their subgoal with noise, odd envs drive at random, so some episodes run
long and others end early and autoreset. The hash covers, at every step, the
observations, rewards, terminations, truncations and every info entry (final
observations and infos of ended episodes included; nothing in them is a wall-clock
time).

Usage::

    python tools/env_hash.py                 # every case
    python tools/env_hash.py --steps 100 --case DRLTH/Town07-Task1-v0

Run it before and after a change: the printed lines must be identical.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time

import numpy as np

#: label -> (env id, make_vec keyword arguments). The five ids of issue 17 plus the
#: paths they do not reach: the social-force crowd (no ORCA in the parallel region) and
#: the density sweep's segment.
CASES: dict[str, tuple[str, dict]] = {
    "DRLTH/Town02-Stage1-v0": ("DRLTH/Town02-Stage1-v0", {}),
    "DRLTH/Town02-Stage2-v0": ("DRLTH/Town02-Stage2-v0", {"extra_obs": ("ranges", "agents")}),
    "DRLTH/Town03-Task2-v0": ("DRLTH/Town03-Task2-v0", {}),
    "DRLTH/Town07-Task1-v0": ("DRLTH/Town07-Task1-v0", {"weather": "random"}),
    "DRLTH/Town02-Task2Crowded-v0": ("DRLTH/Town02-Task2Crowded-v0", {"extra_obs": ("ranges",)}),
    "DRLTH/Town02-Task1-v0+social_force": (
        "DRLTH/Town02-Task1-v0",
        {"scenario": {"crowd_model": "social_force"}},
    ),
    "DRLTH/Density-0.3-v0": ("DRLTH/Density-0.3-v0", {}),
}


def _feed(h, x) -> None:
    """Update ``h`` with a canonical byte form of ``x`` (dicts by sorted key, arrays with
    dtype and shape, object arrays element by element)."""
    if isinstance(x, dict):
        h.update(b"{")
        for k in sorted(x):
            h.update(str(k).encode() + b":")
            _feed(h, x[k])
        h.update(b"}")
    elif isinstance(x, np.ndarray):
        if x.dtype == object:
            h.update(b"O" + repr(x.shape).encode())
            for v in x.ravel():
                _feed(h, v)
        else:
            a = np.ascontiguousarray(x)
            h.update(a.dtype.str.encode() + repr(a.shape).encode())
            h.update(a.tobytes())
    elif isinstance(x, (list, tuple)):
        h.update(b"[")
        for v in x:
            _feed(h, v)
        h.update(b"]")
    elif isinstance(x, np.generic):
        _feed(h, np.asarray(x))
    else:
        h.update(repr(x).encode())  # None, bool, int, float (repr is exact), str


def _actions(obs: dict, rng: np.random.Generator) -> np.ndarray:
    """[E, 2] actions: even envs head for the subgoal (noisy), odd envs drive at random."""
    goal = obs["goal"]  # [E, 3] distance, cos, sin of the bearing
    n = goal.shape[0]
    bearing = np.arctan2(goal[:, 2], goal[:, 1])
    seek = np.stack([np.full(n, 1.6), np.clip(1.5 * bearing, -1.0, 1.0)], axis=1)
    seek += rng.normal(0.0, 0.2, size=(n, 2))
    rand = np.stack([rng.uniform(0.0, 2.0, n), rng.uniform(-1.0, 1.0, n)], axis=1)
    act = np.where((np.arange(n) % 2 == 0)[:, None], seek, rand)
    act[:, 0] = np.clip(act[:, 0], 0.0, 2.0)
    act[:, 1] = np.clip(act[:, 1], -1.0, 1.0)
    return act.astype(np.float32)


def rollout_hash(env_id: str, kwargs: dict, steps: int, num_envs: int, seed: int) -> str:
    """Hex SHA-256 of a seeded rollout (module docstring)."""
    from drlth.envs import make_vec

    env = make_vec(env_id, num_envs, **kwargs)
    rng = np.random.default_rng(seed)
    h = hashlib.sha256()
    obs, info = env.reset(seed=seed)
    _feed(h, (obs, info))
    for _ in range(steps):
        obs, rew, term, trunc, info = env.step(_actions(obs, rng))
        _feed(h, (obs, rew, term, trunc, info))
    env.close()
    return h.hexdigest()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--seed", type=int, default=1234)
    p.add_argument("--case", action="append", choices=sorted(CASES), help="(repeatable)")
    p.add_argument("--times", action="store_true", help="also print seconds per case (stderr)")
    args = p.parse_args(argv)
    for label in args.case or list(CASES):
        env_id, kwargs = CASES[label]
        t0 = time.perf_counter()
        digest = rollout_hash(env_id, kwargs, args.steps, args.num_envs, args.seed)
        print(f"{digest}  {label}", flush=True)
        if args.times:
            print(f"{label}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
