"""Find where the fused simulator step raises: step seeded random commands (as
``tools/repro_sim_crash.py``) with a copy of the world kept before every step; when
``physics_step`` raises, replay that step from the copy with the fused step's pure-Python
body (``py_func``), whose traceback names the compiled kernel that raised, then with that
kernel's body too, one level at a time.

    python tools/capture_sim_crash.py --envs 64 --seconds 600 --seed 3

``--policy`` picks the commands: ``random`` (uniform, 30 % of them v = 0), ``teacher`` (the
privileged teacher plus noise), ``stop`` (v = w = 0: the robot stands still until the time
limit), ``spin`` (v = 0, w = +-w_max), ``straight`` (full speed ahead, off the road soon) or
``mixed`` (each env switches among random, stop, spin, straight and creep, a slow drive
with a near-zero turn rate, every 20 to 200 steps): states a learned policy reaches and the
teacher does not.
"""

from __future__ import annotations

import argparse
import copy
import time
import traceback

import numpy as np

import drlth.envs as de
import drlth.sim.physics as physics_mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="DRLTH/Town02-Task2-v0")
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument(
        "--policy",
        choices=("random", "teacher", "stop", "spin", "straight", "mixed"),
        default="random",
    )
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
    E = args.envs
    lo = vec.single_action_space.low.astype(np.float64)
    hi = vec.single_action_space.high.astype(np.float64)
    # mixed: 0 random, 1 stop, 2 spin, 3 straight, 4 creep; its own generator, so that
    # random and teacher draw the same commands as before it existed
    mrng = np.random.default_rng([args.seed, 1])
    mode = mrng.integers(0, 5, E)
    until = mrng.integers(20, 200, E)
    sign = mrng.choice([-1.0, 1.0], E)
    t0, n = time.time(), 0
    while time.time() - t0 < args.seconds:
        if teacher is not None:
            a = np.clip(teacher.act() + rng.normal(0, 0.3, (E, 2)), lo, hi)
        else:
            if args.policy == "mixed":
                switch = n >= until
                mode[switch] = mrng.integers(0, 5, int(switch.sum()))
                until[switch] = n + mrng.integers(20, 200, int(switch.sum()))
                sign[switch] = mrng.choice([-1.0, 1.0], int(switch.sum()))
                m = mode
            else:
                m = np.full(E, ("random", "stop", "spin", "straight").index(args.policy))
            a = np.stack([rng.uniform(lo[0], hi[0], E), rng.uniform(lo[1], hi[1], E)], 1)
            a[(m == 0) & (rng.random(E) < 0.3), 0] = 0.0
            a[m == 1] = 0.0
            a[m == 2, 0] = 0.0
            a[m == 2, 1] = sign[m == 2] * hi[1]
            a[m == 3, 0] = hi[0]
            a[m == 3, 1] = 0.0
            a[m == 4, 0] = 0.2 * hi[0] * mrng.random(int((m == 4).sum()))
            a[m == 4, 1] = sign[m == 4] * 1e-9 * mrng.random(int((m == 4).sum()))
        a = a.astype(np.float32)
        snap = copy.deepcopy(vec.core.world, dict(keep))
        try:
            vec.step(a)
        except Exception as exc:
            print(f"raised at vector step {n}: {type(exc).__name__}: {exc}", flush=True)
            physics_mod.physics_step = physics_mod.physics_step.py_func  # run_chunks reads it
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
