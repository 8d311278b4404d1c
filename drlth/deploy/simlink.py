"""The simulator as the Navigator's robot: its sensors as typed inputs, the closed loop.

:func:`env_inputs` turns environment ``e`` of an :class:`~drlth.envs.core.EnvCore` into the
messages a robot would deliver at time ``t`` (the FPV mask and BEV map the env observes,
its LiDAR ranges as a scan, the pose and velocities as odometry, the current subgoal as
the goal); :func:`drive` runs a Navigator in a single env's loop (``drlth sim record``,
the replay test). Nothing here imports torch.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from drlth.deploy.types import BevMap, Command, FpvMask, Goal, Odometry, Scan


def env_inputs(core, e: int, t: float) -> list:
    """The inputs of env ``e`` at time ``t``: FpvMask, BevMap, Scan, Goal, Odometry."""
    w = core.world
    r = core._ranges[e]
    pose = w.robot_pose[e]
    goal = w.goal_world()[e]
    rmax = float(core.lidar_range)
    return [
        FpvMask(t, core._fpv_now[e].copy()),
        BevMap(t, core._bev_now[e].copy()),
        Scan(t, np.minimum(r, rmax).astype(np.float32), 0.0, 2 * math.pi / r.size, 0.0, rmax),
        Goal(t, float(goal[0]), float(goal[1])),
        Odometry(
            t,
            float(pose[0]),
            float(pose[1]),
            float(pose[2]),
            float(w.robot_v[e]),
            float(w.robot_w[e]),
        ),
    ]


def drive(
    env,
    nav,
    seed: int,
    max_steps: int | None = None,
    on_step: Callable[[float, list, Command], None] | None = None,
) -> dict:
    """One episode of ``env`` (a single :class:`~drlth.envs.env.DRLTHEnv`) driven by ``nav``.

    :param on_step: called with (t, inputs, command) before each command is applied
        (a recorder writes them).
    :param max_steps: stop after this many steps (``None``: the episode's own end).
    :returns: ``commands`` [N, 2], ``states`` [N] str, ``outcome`` (``stopped`` when
        ``max_steps`` ended it), ``collision``, ``steps``, ``time_s``, ``final_info``.
    """
    env.reset(seed=seed)
    nav.reset()
    core = env.core
    cmds, states = [], []
    info: dict | None = None
    outcome, collision = "", ""
    steps = 0
    while True:
        t = float(core.world.time[0])
        inputs = env_inputs(core, 0, t)
        for m in inputs:
            nav.update(m)
        cmd = nav.step(t)
        if on_step is not None:
            on_step(t, inputs, cmd)
        cmds.append((cmd.v, cmd.w))
        states.append(cmd.state.value)
        _, _, term, trunc, info = env.step(np.array([max(cmd.v, 0.0), cmd.w], np.float32))
        steps += 1
        if term or trunc or (max_steps is not None and steps >= max_steps):
            outcome, collision = info["outcome"], info["collision"]
            break
    return {
        "commands": np.asarray(cmds, np.float64),
        "states": states,
        "outcome": outcome or "stopped",
        "collision": collision,
        "steps": steps,
        "time_s": float(core.world.time[0]),
        "final_info": info,
    }
