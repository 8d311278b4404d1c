"""Reproduce the open simulator crash (docs/TRAINING.md, "Where training stands").

``python tools/repro_sim_crash.py [--crowd sidewalk|road] [--cross-factor X] [--seconds S]``
steps 64 ``DRLTH/Town02-Task2-v0`` envs with seeded random commands (30 % of them v = 0)
and prints the vector step at which ``physics_step`` raised, or ``ok``. Measured on
2026-12-17: the sidewalk crowd raised ``ZeroDivisionError`` inside the fused Numba step at
step 1050 (seed 1, cross_factor 0.0) and within 150 s at the default 0.1; the road crowd
ran 6,853 steps without it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import drlth.envs as de


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--crowd", default="sidewalk", choices=("sidewalk", "road"))
    ap.add_argument("--cross-factor", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=150.0)
    args = ap.parse_args()
    sc = {"crowd": args.crowd, "cross_factor": args.cross_factor}
    vec = de.make_vec("DRLTH/Town02-Task2-v0", num_envs=64, seed=0, scenario=sc)
    vec.reset(seed=args.seed)
    rng = np.random.default_rng(args.seed)
    t0, n = time.time(), 0
    try:
        while time.time() - t0 < args.seconds:
            a = np.stack([rng.uniform(0, 2, 64), rng.uniform(-1, 1, 64)], 1).astype(np.float32)
            a[rng.random(64) < 0.3, 0] = 0.0
            vec.step(a)
            n += 1
    except Exception as exc:  # the bug under study: report it, do not hide it
        print(f"{sc}: raised at vector step {n}: {type(exc).__name__}: {exc}")
        raise SystemExit(1) from None
    print(f"{sc}: ok, {n} vector steps")


if __name__ == "__main__":
    main()
