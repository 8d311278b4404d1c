"""Find where the fused simulator step raises: step seeded random commands (as
``tools/repro_sim_crash.py``) with a copy of the world kept before every step; when
``physics_step`` raises, replay that step from the copy with the fused step's pure-Python
body (``py_func``), whose traceback names the compiled kernel that raised, then with that
kernel's body too, one level at a time.

    python tools/capture_sim_crash.py --envs 64 --seconds 600 --seed 3
"""

from __future__ import annotations

import argparse
import copy
import time
import traceback

import numpy as np

import drlth.envs as de
import drlth.sim.world as world_mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="DRLTH/Town02-Task2-v0")
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--policy", choices=("random", "teacher"), default="random")
    args = ap.parse_args()
    vec = de.make_vec(args.env, num_envs=args.envs, seed=0)
    vec.reset(seed=args.seed)
    rng = np.random.default_rng(args.seed)
    teacher = None
    if args.policy == "teacher":
        from drlth.rl.teacher import make_teacher

        teacher = make_teacher(vec)
    w = vec.core.world
    keep = {id(w.town): w.town}
    for name in ("graph", "sensors", "config", "scenario"):
        if hasattr(w, name):
            keep[id(getattr(w, name))] = getattr(w, name)
    t0, n = time.time(), 0
    while time.time() - t0 < args.seconds:
        E = args.envs
        if teacher is None:
            a = np.stack([rng.uniform(0, 2, E), rng.uniform(-1, 1, E)], 1).astype(np.float32)
            a[rng.random(E) < 0.3, 0] = 0.0
        else:
            a = np.clip(teacher.act() + rng.normal(0, 0.3, (E, 2)), [0, -1], [2, 1])
            a = a.astype(np.float32)
        snap = copy.deepcopy(vec.core.world, dict(keep))
        try:
            vec.step(a)
        except Exception as exc:
            print(f"raised at vector step {n}: {type(exc).__name__}: {exc}", flush=True)
            world_mod.physics_step = world_mod.physics_step.py_func
            try:
                snap.step(a.copy())
                print("the pure-Python replay of the fused step did not raise")
            except Exception:
                traceback.print_exc()
            np.savez_compressed(
                "/tmp/sim_crash_state.npz",
                action=a,
                **{k: v for k, v in vars(snap).items() if isinstance(v, np.ndarray)},
            )
            raise SystemExit(1) from None
        n += 1
    print(f"ok, {n} vector steps")


if __name__ == "__main__":
    main()
