"""Simulator throughput: batched env steps per second (Numba compile time excluded)."""

from __future__ import annotations

import time

import numpy as np


def add_arguments(p) -> None:
    p.add_argument("--env-id", default="DRLTH/Town02-Task2-v0")
    p.add_argument("--num-envs", type=int, default=64, help="environments stepped together")
    p.add_argument("--steps", type=int, default=100, help="timed vector steps per figure")
    p.add_argument("--warmup", type=int, default=10, help="untimed steps (compile, caches)")
    p.add_argument("--history", type=int, default=1, help="frames per observation stack")
    p.add_argument("--no-sensors", action="store_true", help="agents only (no BEV/FPV/LiDAR)")
    p.add_argument(
        "--sweep",
        default="10,66,130",
        help="comma-separated pedestrian counts to time as well ('' to skip)",
    )
    p.add_argument("--profile", action="store_true", help="also report time per stage")
    p.add_argument(
        "--omp-wait",
        choices=("passive", "active"),
        default=None,
        help="OpenMP wait policy of Numba's parallel kernels (default: the environment's "
        "OMP_WAIT_POLICY, else passive as drlth.sim sets it). Since the step runs its "
        "chunks on Python threads, only the raw sensors' kernel uses OpenMP, and this "
        "benchmark does not call it (docs/ARCHITECTURE.md, Simulator speed)",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=0,
        help="Numba threads for the batched kernels (0: Numba's default, all cores); "
        "1 is faster on a machine whose cores are busy with other work",
    )


def _measure(env_id: str, num_envs: int, steps: int, warmup: int, history: int, sensors: bool,
             pedestrians: int | None = None, profile: bool = False) -> dict:  # fmt: skip
    from drlth.envs import make_vec

    kw = {"history": history}
    if pedestrians is not None:
        kw["scenario"] = {"pedestrians": pedestrians}
    t0 = time.perf_counter()
    env = make_vec(env_id, num_envs, seed=0, **kw)
    rng = np.random.default_rng(0)
    actions = rng.uniform([0.0, -1.0], [2.0, 1.0], size=(warmup + steps, num_envs, 2))
    core = env.core
    if not sensors:
        core.sensors_on = False  # agents only: skip rendering the sensors
    for t in range(warmup):
        env.step(actions[t])
    # load the sensor kernel that resets use, so no load lands in the timed steps
    w = core.world
    w.sensors.observe(
        w.robot_pose[:1], w.discs[:1], w.boxes[:1], w.weather[:1], w.seed[:1], w.steps[:1]
    )
    setup_s = time.perf_counter() - t0
    stages: dict[str, float] = {}
    if profile:
        import cProfile
        import pstats

        prof = cProfile.Profile()
        prof.enable()
    t1 = time.perf_counter()
    for t in range(warmup, warmup + steps):
        env.step(actions[t])
    dt = time.perf_counter() - t1
    if profile:
        prof.disable()
        st = pstats.Stats(prof)
        total = sum(v[2] for v in st.stats.values())  # tottime
        for (file, _line, func), v in st.stats.items():
            key = f"{file.split('/drlth/')[-1]}:{func}"
            stages[key] = stages.get(key, 0.0) + v[2]
        stages = {k: round(100 * v / total, 1) for k, v in
                  sorted(stages.items(), key=lambda kv: -kv[1])[:10]}  # fmt: skip
    sc = core.config.scenario
    out = {
        "env_steps_per_s": round(steps * num_envs / dt, 1),
        "num_envs": num_envs,
        "agents": {
            "pedestrians": sc.pedestrians,
            "cyclists": sc.cyclists,
            "vehicles": sc.vehicles,
            "static": sc.parked_cars + sc.barriers,
        },
        "setup_and_compile_s": round(setup_s, 2),
    }
    if profile:
        out["profile_percent"] = stages
    return out


def run(args) -> dict:
    import os

    import numba
    import numba.np.ufunc.parallel as numba_parallel

    from drlth.errors import ConfigError

    if args.omp_wait is not None:
        if numba_parallel._is_initialized and os.environ.get("OMP_WAIT_POLICY") != (
            args.omp_wait.upper()
        ):
            raise ConfigError("--omp-wait: the OpenMP runtime is already loaded")
        os.environ["OMP_WAIT_POLICY"] = args.omp_wait.upper()  # read when OpenMP loads
    from drlth.sim import set_numba_threads  # (sets the OpenMP wait policy first)

    if args.threads < 0 or args.threads > numba.config.NUMBA_NUM_THREADS:
        raise ConfigError(
            f"--threads must be in 0..{numba.config.NUMBA_NUM_THREADS}, got {args.threads}"
        )
    set_numba_threads(args.threads)
    sensors = not args.no_sensors
    main = _measure(args.env_id, args.num_envs, args.steps, args.warmup, args.history, sensors,
                    profile=args.profile)  # fmt: skip
    result = {
        "env_steps_per_s": main["env_steps_per_s"],
        "num_envs": args.num_envs,
        "agents": main["agents"],
        "scenario": args.env_id,
        "sensors": ["lidar_ranges", "bev", "fpv"] if sensors else [],
        "history": args.history,
        "threads": numba.get_num_threads(),
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "").lower(),
        "setup_and_compile_s": main["setup_and_compile_s"],
    }
    if args.profile:
        result["profile_percent"] = main["profile_percent"]
    if args.sweep:
        sweep = {}
        for n in [int(x) for x in args.sweep.split(",") if x.strip()]:
            r = _measure(args.env_id, args.num_envs, args.steps, args.warmup, args.history,
                         sensors, pedestrians=n)  # fmt: skip
            sweep[str(n)] = r["env_steps_per_s"]
        result["pedestrian_sweep_env_steps_per_s"] = sweep
    return result
