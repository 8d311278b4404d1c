"""A tiny kinematic scene with the env's observation and info contract: ``DRLTH/Toy-v0``.

:class:`ToyScene` is a stand-in for the simulator's envs in tests and examples: a
unicycle robot (2.2 m x 1.5 m footprint) on an empty plane drives to one goal
past static discs and pedestrians that walk at constant velocity. It gives
the observation keys ``velocity``, ``goal``, ``ranges`` (360 beams, 15 m) and
``agents`` (32, 7) and the info keys of ARCHITECTURE.md "Environment", so
planners and the evaluation runner can be tested without the simulator. It has
no lanes, no FPV/BEV and no reward shaping (reward = progress).

It is registered as :data:`TOY_ENV_ID`: ``gymnasium.make("DRLTH/Toy-v0", n_pedestrians=3)``
(keyword arguments are :class:`ToySceneConfig` fields, strictly checked), so the evaluation
runner makes it like any other env.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from drlth.config import load_dataclass
from drlth.envs.registration import TOY_ENV_ID  # noqa: F401  (its id, re-exported)
from drlth.envs.robot import (
    LIDAR_RANGE_M,
    V_MAX,
    V_MIN,
    W_MAX,
    W_MIN,
    action_limits,
    footprint_distance,
)


@dataclass(frozen=True)
class ToySceneConfig:
    """Layout of a :class:`ToyScene`."""

    goal_distance_m: float = 20.0  #: goal straight ahead at this distance [m]
    n_static: int = 0  #: random static discs between start and goal
    n_pedestrians: int = 0  #: random pedestrians crossing the path
    static: tuple[tuple[float, float, float], ...] = ()  #: fixed discs (x, y, radius) [m]
    dt: float = 0.1  #: control period [s]
    time_limit_s: float = 60.0  #: episode time limit [s]
    goal_tolerance_m: float = 1.0  #: success radius [m]


class ToyScene(gym.Env):
    """Single env: ``reset(seed) -> (obs, info)``,
    ``step(action) -> (obs, reward, terminated, truncated, info)``.

    :param config: the layout; or give its fields as keyword arguments.
    :param extra_obs: accepted for the env's interface; ``ranges`` and ``agents`` are always
        observed.
    :raises ConfigError: an unknown config key or a bad value.
    """

    def __init__(
        self, config: ToySceneConfig | None = None, extra_obs: tuple = (), **kwargs: Any
    ) -> None:
        if config is not None and kwargs:
            raise TypeError("give either config or its fields as keyword arguments")
        self.config = config or load_dataclass(ToySceneConfig, kwargs, where="toy")
        self._rng = np.random.default_rng(0)
        low, high = action_limits()
        self.action_space = spaces.Box(low, high, dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "velocity": spaces.Box(low, high, dtype=np.float32),
                "goal": spaces.Box(
                    np.array([0.0, -1.0, -1.0], np.float32),
                    np.array([np.inf, 1.0, 1.0], np.float32),
                    dtype=np.float32,
                ),
                "ranges": spaces.Box(0.0, LIDAR_RANGE_M, (360,), np.float32),
                "agents": spaces.Box(-np.inf, np.inf, (32, 7), np.float32),
            }
        )

    # -- scene ------------------------------------------------------------------
    def reset(self, seed: int | None = None, options=None):
        """Start a new episode; the layout is drawn from ``seed``."""
        cfg = self.config
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        rng = self._rng
        self.pose = np.array([0.0, 0.0, 0.0])
        self.v = 0.0
        self.w = 0.0
        self.t = 0.0
        self.goal = np.array([cfg.goal_distance_m, 0.0])
        discs = [list(d) for d in cfg.static]
        for _ in range(cfg.n_static):
            x = rng.uniform(5.0, cfg.goal_distance_m - 4.0)
            discs.append([x, rng.uniform(-1.5, 1.5), rng.uniform(0.3, 0.6)])
        self.static = np.array(discs, dtype=np.float64).reshape(-1, 3)
        n = cfg.n_pedestrians
        if (cfg.n_static or n) and cfg.goal_distance_m < 10.0:
            raise ValueError("random obstacles need goal_distance_m >= 10")
        side = rng.choice([-1.0, 1.0], size=n)
        far = max(cfg.goal_distance_m - 2.0, 6.0)
        self.ped_pos = np.column_stack(
            [rng.uniform(6.0, far, n), side * rng.uniform(4.0, 8.0, n)]
        ).reshape(n, 2)
        self.ped_vel = np.column_stack([np.zeros(n), -side * rng.uniform(0.5, 1.2, n)])
        self.ped_radius = np.full(n, 0.3)
        return self._obs(), self._info("", "")

    def _disc_list(self) -> np.ndarray:
        ped = np.column_stack([self.ped_pos, self.ped_radius])
        return np.concatenate([self.static, ped], axis=0)  # [D, 3]

    def _obs(self) -> dict[str, np.ndarray]:
        x, y, yaw = self.pose
        c, s = np.cos(yaw), np.sin(yaw)
        dg = self.goal - self.pose[:2]
        gr = np.array([c * dg[0] + s * dg[1], -s * dg[0] + c * dg[1]])
        dist = float(np.hypot(*gr))
        bearing = np.arctan2(gr[1], gr[0])
        goal = np.array([dist, np.cos(bearing), np.sin(bearing)], dtype=np.float32)
        discs = self._disc_list()
        ang = yaw + np.arange(360) * (2 * np.pi / 360)  # world beam angles
        ranges = np.full(360, LIDAR_RANGE_M)
        if discs.shape[0]:
            ox = discs[:, 0] - x
            oy = discs[:, 1] - y
            dx, dy = np.cos(ang)[:, None], np.sin(ang)[:, None]
            b = dx * ox + dy * oy  # [R, D]
            disc = b * b - (ox * ox + oy * oy - discs[:, 2] ** 2)
            hit = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
            hit = np.where(hit > 0, hit, np.inf)
            ranges = np.minimum(ranges, hit.min(axis=1))
        agents = np.zeros((32, 7), dtype=np.float32)
        ns = self.static.shape[0]
        vel = np.concatenate([np.zeros((ns, 2)), self.ped_vel], axis=0)
        cls = np.concatenate([np.full(ns, 4.0), np.full(self.ped_pos.shape[0], 1.0)])
        if discs.shape[0]:
            rel = discs[:, :2] - self.pose[:2]
            d = np.hypot(rel[:, 0], rel[:, 1])
            order = [k for k in np.argsort(d) if d[k] <= 15.0][:32]
            for row, k in enumerate(order):
                agents[row] = [
                    c * rel[k, 0] + s * rel[k, 1],
                    -s * rel[k, 0] + c * rel[k, 1],
                    c * vel[k, 0] + s * vel[k, 1],
                    -s * vel[k, 0] + c * vel[k, 1],
                    discs[k, 2],
                    cls[k],
                    1.0,
                ]
        return {
            "velocity": np.array([self.v, self.w], dtype=np.float32),
            "goal": goal,
            "ranges": ranges.astype(np.float32),
            "agents": agents,
        }

    def _min_ped_dist(self) -> float:
        if self.ped_pos.shape[0] == 0:
            return float("inf")
        d = footprint_distance(self.ped_pos[:, 0], self.ped_pos[:, 1], *self.pose) - self.ped_radius
        return float(d.min())

    def _info(self, collision: str, outcome: str, clipped: bool = False) -> dict:
        return {
            "pose": self.pose.astype(np.float32),
            "v": self.v,
            "w": self.w,
            "t": self.t,
            "collision": collision,
            "is_success": outcome == "success",
            "outcome": outcome,
            "min_ped_dist": self._min_ped_dist(),
            "goal_world": self.goal.astype(np.float32),
            "action_clipped": clipped,
        }

    def step(self, action):
        """Apply (v, w) for one control period (4 sub-steps, collisions at each)."""
        cfg = self.config
        a = np.asarray(action, dtype=np.float64).reshape(2)
        v, w = float(np.clip(a[0], V_MIN, V_MAX)), float(np.clip(a[1], W_MIN, W_MAX))
        clipped = bool(v != a[0] or w != a[1])
        self.v, self.w = v, w
        d_before = float(np.hypot(*(self.goal - self.pose[:2])))
        collision = ""
        sub = 4
        h = cfg.dt / sub
        for _ in range(sub):
            x, y, yaw = self.pose
            self.pose = np.array([x + v * np.cos(yaw) * h, y + v * np.sin(yaw) * h, yaw + w * h])
            self.ped_pos = self.ped_pos + self.ped_vel * h
            discs = self._disc_list()
            if discs.shape[0]:
                d = footprint_distance(discs[:, 0], discs[:, 1], *self.pose) - discs[:, 2]
                k = int(np.argmin(d))
                if d[k] <= 0.0:
                    collision = "static" if k < self.static.shape[0] else "pedestrian"
                    break
        self.pose[2] = (self.pose[2] + np.pi) % (2 * np.pi) - np.pi
        self.t = round(self.t + cfg.dt, 9)
        d_after = float(np.hypot(*(self.goal - self.pose[:2])))
        outcome = ""
        if collision:
            outcome = "collision"
        elif d_after < cfg.goal_tolerance_m:
            outcome = "success"
        terminated = outcome != ""
        truncated = not terminated and self.t >= cfg.time_limit_s - 1e-9
        if truncated:
            outcome = "timeout"
        return (
            self._obs(),
            d_before - d_after,
            terminated,
            truncated,
            self._info(collision, outcome, clipped),
        )

    def close(self) -> None:
        """Nothing to release."""
