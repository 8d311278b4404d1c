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
        # the clock at nanosecond resolution, as a ROS clock (and a bag) has it
        t = round(float(core.world.time[0]) * 1e9) * 1e-9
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


class NavigatorPolicy:
    """The Navigator behind the evaluation's policy protocol (``act(obs) -> (v, w)``), so
    that ``drlth.eval``'s own episode loop, seeds and metrics evaluate it.

    Each ``act`` is one control tick ``period`` after the previous one. The observation
    gives the goal in the robot frame, so the odometry is the robot at the origin of its
    own frame and the goal the point (d cos b, d sin b): the Navigator recovers the same
    (d, cos b, sin b). ``ranges`` (360 beams) feed the safety layer.
    """

    name = "navigator"

    def __init__(self, nav, period: float = 0.1, lidar_range: float = 15.0) -> None:
        self.nav = nav
        self.period = period
        self.lidar_range = lidar_range
        safety = nav.robot.safety.enabled
        self.obs_keys = ("fpv", "bev", "velocity", "goal") + (("ranges",) if safety else ())
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.nav.reset()
        self.k = 0
        self.states: dict[str, int] = {}

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        t = self.k * self.period
        self.k += 1
        fpv = np.asarray(obs["fpv"]).reshape(-1, 84, 84)[-1]
        bev = np.asarray(obs["bev"]).reshape(-1, 64, 64)[-1]
        v, w = (float(x) for x in np.asarray(obs["velocity"], np.float64))
        d, c, s = (float(x) for x in np.asarray(obs["goal"], np.float64))
        msgs = [
            FpvMask(t, fpv),
            BevMap(t, bev),
            Odometry(t, 0.0, 0.0, 0.0, v, w),
            Goal(t, d * c, d * s),
        ]
        if "ranges" in obs:
            r = np.asarray(obs["ranges"], np.float32)
            msgs.append(Scan(t, r, 0.0, 2 * math.pi / r.size, 0.0, self.lidar_range))
        for m in msgs:
            self.nav.update(m)
        cmd = self.nav.step(t)
        self.states[cmd.state.value] = self.states.get(cmd.state.value, 0) + 1
        return np.array([max(cmd.v, 0.0), cmd.w], np.float32)


def closed_loop(
    robot, onnx, checkpoint, town: str = "Town02", task: int = 1, episodes: int = 10,
    seed_offset: int = 0, progress=None, scenario: dict | None = None,
) -> dict:  # fmt: skip
    """SR and AT of ``drlth eval``'s policy (``checkpoint``, torch) and of the Navigator
    (``onnx``) with the safety layer off and on, on the same evaluation seeds, through
    ``drlth.eval``'s episode loop and metrics (single process).

    :param scenario: scenario fields overriding the task's (as ``drlth eval --scenario``).
    :returns: one summary per method (``episodes``, ``sr``, ``at_s``, ``collision``,
        ``timeout``...) and ``same_outcome``: the share of seeds where the Navigator
        without the layer ends as the eval policy does.
    """
    from dataclasses import replace

    from drlth.deploy.navigator import Navigator, OnnxPolicy
    from drlth.eval.metrics import summarize
    from drlth.eval.runner import EnvSpec, eval_seeds, make_env, run_episode, task_env_id
    from drlth.policies import load_policy

    seeds = eval_seeds(episodes, seed_offset)
    kwargs = {"scenario": dict(scenario)} if scenario else {}
    spec = EnvSpec(env_id=task_env_id(town, task), town=town, task=task, kwargs=kwargs)
    methods = {"eval": load_policy(checkpoint)}
    for name, on in (("navigator_off", False), ("navigator_on", True)):
        r = replace(robot, safety=replace(robot.safety, enabled=on))
        pol = OnnxPolicy(onnx, r.limits.v_max, r.limits.w_max)
        methods[name] = NavigatorPolicy(Navigator(r, pol), r.policy.period_s)
    out: dict = {"town": town, "task": task, "seeds": [seeds[0], seeds[-1]]}
    outcomes: dict = {}
    for name, policy in methods.items():
        env = make_env(spec, tuple(policy.obs_keys))
        rows = []
        for s in seeds:
            m, _, _ = run_episode(env, policy, s)
            rows.append(dict(m.__dict__))
            if progress:
                progress(name, s, rows[-1]["outcome"])
        outcomes[name] = [r["outcome"] for r in rows]
        keys = ("episodes", "success", "collision", "timeout", "sr", "sr_lo", "sr_hi", "at_s")
        summ = summarize(rows, seed=seed_offset)
        out[name] = {k: summ[k] for k in keys}
    same = [a == b for a, b in zip(outcomes["eval"], outcomes["navigator_off"])]
    out["same_outcome_off_vs_eval"] = sum(same) / len(same)
    return out
