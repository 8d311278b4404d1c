"""Micro-benchmark of the traffic kernel on Town02, CPU time per env sub-step.

Run: ``MV=12 MC=8 .venv/bin/python tests/sim/traffic/bench_traffic.py`` (not a test).
The first call (Numba compile or cache load) is excluded.
"""

from __future__ import annotations

import os
import time

import numpy as np

from drlth.maps import load_town
from drlth.sim.traffic import (
    CyclistParams,
    LaneGraph,
    TrafficState,
    VehicleParams,
    place_static_obstacles,
    spawn_cyclists,
    spawn_vehicles,
    step_traffic,
    write_env,
)


def main() -> None:
    """Print the kernel's CPU time per env sub-step for E=16 Town02 envs."""
    n_env, mv, mc, mp = 16, int(os.environ.get("MV", 25)), int(os.environ.get("MC", 20)), 46
    town = load_town("Town02")
    g = LaneGraph.from_town(town)
    st = TrafficState.empty(n_env, mv, mc)
    rng = np.random.default_rng(0)
    boxes = np.zeros((n_env, 7, 6), np.float32)  # slot 0: a (parked) robot slot left empty
    for e in range(n_env):
        sb, sh = place_static_obstacles(town, rng, 4, 2)
        boxes[e, 1:, :5] = sb
        boxes[e, 1:, 5] = sh
        vs = spawn_vehicles(g, rng, mv, min_gap=8.0)
        cs = spawn_cyclists(g, rng, mc, keep_clear=[(x, y, 3.0) for x, y in vs.pos])
        write_env(st, e, seed=e, vehicles=vs, cyclists=cs, initial_speed=0.5)
    idx = rng.integers(0, g.lane_xy.shape[0], (n_env, mp))
    discs = np.zeros((n_env, mp, 4), np.float32)  # pedestrians scattered over the roads
    discs[..., :2] = g.lane_xy[idx] + rng.normal(0, 3, (n_env, mp, 2))
    discs[..., 2] = 0.3
    bv = np.zeros((n_env, 7, 2), np.float32)
    dv = np.zeros((n_env, mp, 2), np.float32)
    vp, cp = VehicleParams().as_array(), CyclistParams().as_array()
    step_traffic(g, st, 0.05, boxes, discs, bv, dv, vp, cp)  # compile / load
    n = 200
    t = time.process_time()
    for _ in range(n):
        step_traffic(g, st, 0.05, boxes, discs, bv, dv, vp, cp)
    dt = time.process_time() - t
    print(f"Mv={mv} Mc={mc} Mp={mp}: {dt / n / n_env * 1e6:.1f} us CPU per env sub-step")


if __name__ == "__main__":
    main()
