"""Raw-sensor throughput: RGB camera plus LiDAR point cloud per env step (compile excluded).

:func:`measure_raw_sensors` steps a native VectorEnv (its own geometric sensors included)
and renders the raw sensors of every env after each step with a
:class:`~drlth.sim.sensors.raw.RawSensorRig` on the env's world. It times, per repeat:

* ``render``: the raw sensors alone (RGB + label + semantic image, and the labelled
  16 x 1800 cloud of every env), the issue's "env steps/s of the raw sensors";
* ``camera`` and ``lidar``: each sensor alone;
* ``step``: the env step alone, and ``step_and_render``: both, the rate an env that also
  renders raw sensors would step at.

Wall-clock rates are what a user sees; on a machine whose cores are busy with other work
they fall with the share of the cores this process gets, so the process CPU time
(``time.process_time``, all threads) is reported beside them, and the load average.

:func:`measure` is the hook of ``drlth bench perception`` (:mod:`drlth.bench.perception`
merges its flat dict of numbers under ``raw_sensors_*``).
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

#: Issue 15's target for the raw sensors (RGB + point cloud, 64 envs) [env steps/s].
TARGET_ENV_STEPS_PER_S = 1000.0


def _timed(fn, steps: int) -> tuple[float, float]:
    """(wall, CPU) seconds of ``steps`` calls of ``fn``."""
    w0, c0 = time.perf_counter(), time.process_time()
    for t in range(steps):
        fn(t)
    return time.perf_counter() - w0, time.process_time() - c0


def measure_raw_sensors(
    env_id: str = "DRLTH/Town02-Task2-v0",
    num_envs: int = 64,
    steps: int = 20,
    warmup: int = 3,
    repeats: int = 3,
    width: int = 84,
    height: int = 84,
    weather: str = "mixed",
) -> dict:
    """Raw-sensor rates on ``num_envs`` envs of ``env_id`` (module docstring).

    :param weather: ``mixed`` (the four weathers in turn over the envs) or one weather name.
    :returns: a JSON-ready dict; rates in env steps (frames of every env) per second.
    """
    from drlth.envs import make_vec
    from drlth.sim.sensors import WEATHER_NAMES
    from drlth.sim.sensors.raw import RawCameraConfig, RawSensorConfig, RawSensorRig

    t0 = time.perf_counter()
    env = make_vec(env_id, num_envs, seed=0, history=1)
    world = env.core.world
    rig = RawSensorRig.from_world(
        world, RawSensorConfig(camera=RawCameraConfig(width=width, height=height))
    )
    out = rig.allocate(num_envs)
    rng = np.random.default_rng(0)
    actions = rng.uniform([0.0, -1.0], [2.0, 1.0], size=(warmup + steps, num_envs, 2))
    actions = actions.astype(np.float32)
    codes = (
        np.arange(num_envs) % len(WEATHER_NAMES)
        if weather == "mixed"
        else np.full(num_envs, WEATHER_NAMES.index(weather))
    )

    def render(_t: int, **kw) -> None:
        # the world's state, read-only; the raw sensors' weather codes are the bench's own
        w = world
        rig.render(w.robot_pose, w.discs, w.boxes, codes, w.seed, w.steps, out, **kw)

    for t in range(warmup):  # compile and warm the caches: not timed
        env.step(actions[t])
        render(t)
    setup_s = time.perf_counter() - t0
    load0 = os.getloadavg()
    runs: dict[str, list[tuple[float, float]]] = {
        k: [] for k in ("render", "camera", "lidar", "step", "step_and_render")
    }
    for _ in range(repeats):
        runs["render"].append(_timed(render, steps))
        runs["camera"].append(_timed(lambda t: render(t, lidar=False), steps))
        runs["lidar"].append(_timed(lambda t: render(t, camera=False), steps))
        runs["step"].append(_timed(lambda t: env.step(actions[warmup + t]), steps))

        def both(t: int) -> None:
            env.step(actions[warmup + t])
            render(t)

        runs["step_and_render"].append(_timed(both, steps))
    env.close()
    n = steps * num_envs

    def rate(k: str, i: int) -> float:
        return round(statistics.median(n / r[i] for r in runs[k]), 1)

    import numba

    sc = world.scenario
    return {
        "raw_render_env_steps_per_s": rate("render", 0),
        "camera_env_steps_per_s": rate("camera", 0),
        "lidar_env_steps_per_s": rate("lidar", 0),
        "env_steps_per_s_step_only": rate("step", 0),
        "env_steps_per_s_step_and_raw": rate("step_and_render", 0),
        "per_cpu_second": {
            "raw_render": rate("render", 1),
            "camera": rate("camera", 1),
            "lidar": rate("lidar", 1),
            "step_only": rate("step", 1),
            "step_and_raw": rate("step_and_render", 1),
        },
        "all_repeats_raw_render_env_steps_per_s": [round(n / r[0], 1) for r in runs["render"]],
        "num_envs": num_envs,
        "image": [height, width],
        "lidar": [rig.config.lidar.rings, rig.config.lidar.columns],
        "points_per_frame": rig.config.lidar.rings * rig.config.lidar.columns,
        "weather": weather,
        "scenario": env_id,
        "agents": {
            "pedestrians": sc.pedestrians,
            "cyclists": sc.cyclists,
            "vehicles": sc.vehicles,
            "static": sc.parked_cars + sc.barriers,
        },
        "steps": steps,
        "repeats": repeats,
        "threads": numba.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "load_average_before": [round(v, 2) for v in load0],
        "load_average_after": [round(v, 2) for v in os.getloadavg()],
        "setup_and_compile_s": round(setup_s, 1),
    }


def measure(num_envs: int, steps: int) -> dict[str, float | int | bool]:
    """The raw-sensor figures of ``drlth bench perception`` as a flat dict of numbers.

    :func:`measure_raw_sensors` on ``DRLTH/Town02-Task2-v0`` with the four weathers in turn
    over the envs, 84x84 images, 3 untimed warm-up steps and one timed run of ``steps`` steps
    per figure. Rates in env steps (frames of every env) per second of wall clock
    (``*_per_s``) and per CPU-second of the process (``*_per_cpu_s``): ``env_steps`` (RGB +
    label + semantic image and the labelled cloud, the issue's figure), ``camera``,
    ``lidar``, ``step_only`` (the env step with its geometric sensors) and ``step_and_raw``.
    """
    from drlth.errors import ConfigError

    if num_envs < 1 or steps < 1:
        raise ConfigError(
            f"raw sensors: --raw-envs and --raw-steps must be >= 1, got {num_envs}, {steps}"
        )
    r = measure_raw_sensors(num_envs=num_envs, steps=steps, warmup=3, repeats=1)
    cpu = r["per_cpu_second"]
    rate = r["raw_render_env_steps_per_s"]
    return {
        "env_steps_per_s": rate,
        "camera_env_steps_per_s": r["camera_env_steps_per_s"],
        "lidar_env_steps_per_s": r["lidar_env_steps_per_s"],
        "step_only_env_steps_per_s": r["env_steps_per_s_step_only"],
        "step_and_raw_env_steps_per_s": r["env_steps_per_s_step_and_raw"],
        "env_steps_per_cpu_s": cpu["raw_render"],
        "camera_env_steps_per_cpu_s": cpu["camera"],
        "lidar_env_steps_per_cpu_s": cpu["lidar"],
        "step_only_env_steps_per_cpu_s": cpu["step_only"],
        "step_and_raw_env_steps_per_cpu_s": cpu["step_and_raw"],
        "target_env_steps_per_s": TARGET_ENV_STEPS_PER_S,
        "meets_target": bool(rate >= TARGET_ENV_STEPS_PER_S and num_envs >= 64),
        "num_envs": num_envs,
        "steps": steps,
        "image_height": r["image"][0],
        "image_width": r["image"][1],
        "points_per_frame": r["points_per_frame"],
        "numba_threads": r["threads"],
        "setup_and_compile_s": r["setup_and_compile_s"],
    }
