"""Perception: raw-sensor frames per second (RGB camera + LiDAR cloud, compile excluded)."""

from __future__ import annotations


def add_arguments(p) -> None:
    p.add_argument("--env-id", default="DRLTH/Town02-Task2-v0")
    p.add_argument("--num-envs", type=int, default=64, help="environments rendered together")
    p.add_argument("--steps", type=int, default=20, help="timed steps per figure")
    p.add_argument("--warmup", type=int, default=3, help="untimed steps (compile, caches)")
    p.add_argument("--repeats", type=int, default=3, help="figures per rate (median reported)")
    p.add_argument("--size", type=int, default=84, help="camera image side [pixels]")
    p.add_argument(
        "--weather",
        default="mixed",
        choices=("mixed", "sunny", "night", "fog", "rain"),
        help="weather of the raw sensors (mixed: the four in turn over the envs)",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=0,
        help="Numba threads for the batched kernels (0: Numba's default, all cores)",
    )


def run(args) -> dict:
    import numba

    from drlth.bench.raw_sensors import measure_raw_sensors
    from drlth.errors import ConfigError
    from drlth.sim import set_numba_threads

    if args.threads < 0 or args.threads > numba.config.NUMBA_NUM_THREADS:
        raise ConfigError(
            f"--threads must be in 0..{numba.config.NUMBA_NUM_THREADS}, got {args.threads}"
        )
    for name in ("num_envs", "steps", "repeats", "size"):
        if getattr(args, name) < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be >= 1")
    set_numba_threads(args.threads)
    raw = measure_raw_sensors(
        args.env_id, args.num_envs, args.steps, args.warmup, args.repeats, args.size,
        args.size, args.weather,
    )  # fmt: skip
    return {"raw_sensors": raw}
