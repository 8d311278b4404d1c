"""The batched core shared by :class:`~drlth.envs.env.DRLTHEnv` and the native VectorEnv.

It owns the :class:`~drlth.sim.world.World`, the reward tracker (Eq. 2-10),
the frame history and the per-environment random generators, and turns a
world step into observations, rewards, terminations and infos. It does not
reset on its own: the VectorEnv adds autoreset, the single Env does not.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from gymnasium import spaces

from drlth.config import load_dataclass
from drlth.envs.perception import PERCEPTION_MODES, LearnedPerception, LearnedPerceptionConfig
from drlth.envs.reward import TERMS, RewardConfig, RewardTracker, closest_approach, total
from drlth.envs.robot import action_limits
from drlth.errors import ConfigError, SensorDataError
from drlth.history import FrameHistory
from drlth.sim.geometry import COLLISION_CLASSES, NO_COLLISION
from drlth.sim.scenario import ScenarioConfig
from drlth.sim.sensors import SensorConfig
from drlth.sim.towns import check_route_fits
from drlth.sim.world import WEATHERS, World, WorldConfig

#: Optional observation keys (docs/ARCHITECTURE.md).
EXTRA_OBS = ("ranges", "agents")
AGENTS_K = 32
OUTCOMES = ("", "success", "collision", "timeout")
# name tables for the per-step info arrays (object arrays of str, indexed by code)
_OUTCOME_NAMES = np.array(OUTCOMES, dtype=object)
_COLLISION_NAMES = np.array(COLLISION_CLASSES, dtype=object)
_WEATHER_NAMES = np.array(WEATHERS, dtype=object)


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines an environment (loaded strictly from YAML or kwargs)."""

    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    history: int = 6
    """Frames per observation stack T (1 for trainers that keep their own history)."""
    extra_obs: tuple[str, ...] = ()
    """Optional observation keys: ``ranges`` (LiDAR ranges), ``agents`` (states in range)."""
    perception: str = "geometric"
    """Where the masks come from: ``geometric`` (rendered from the map, with the weather's
    noise models) or ``learned`` (the networks of ``learned`` on the raw sensors,
    :mod:`drlth.envs.perception`)"""
    learned: LearnedPerceptionConfig = field(default_factory=LearnedPerceptionConfig)
    """The networks of ``perception: learned``."""

    def __post_init__(self) -> None:
        if not isinstance(self.history, int) or self.history < 1:
            raise ConfigError(f"history must be a positive integer, got {self.history!r}")
        if self.perception not in PERCEPTION_MODES:
            raise ConfigError(
                f"perception must be one of {', '.join(PERCEPTION_MODES)}, got {self.perception!r}"
            )
        if self.perception == "geometric" and (self.learned.erfnet or self.learned.bevnet):
            raise ConfigError("learned.erfnet / learned.bevnet are set but perception is geometric")
        bad = [k for k in self.extra_obs if k not in EXTRA_OBS]
        if bad:
            raise ConfigError(
                f"unknown extra observation key(s) {bad}; choose from {', '.join(EXTRA_OBS)}"
            )


def make_config(base: dict[str, Any] | None = None, **kwargs: Any) -> EnvConfig:
    """An :class:`EnvConfig` from a registered base mapping updated by user ``kwargs``.

    Convenience keywords: ``weather`` (sets ``world.weather``), ``crowd_model``
    (sets ``scenario.crowd_model``); nested mappings ``scenario``, ``world``,
    ``reward`` update the base key by key. Unknown keys raise ConfigError.
    """
    data: dict[str, Any] = {
        k: (dict(v) if isinstance(v, dict) else v) for k, v in (base or {}).items()
    }
    for key in ("scenario", "world", "reward"):
        data.setdefault(key, {})
    if "weather" in kwargs:
        data["world"]["weather"] = kwargs.pop("weather")
    if "crowd_model" in kwargs:
        data["scenario"]["crowd_model"] = kwargs.pop("crowd_model")
    for key, value in kwargs.items():
        if key in ("scenario", "world", "reward"):
            if isinstance(value, dict):
                data[key].update(value)
            else:
                data[key] = value
        elif key == "extra_obs":
            data[key] = tuple(value)
        else:
            data[key] = value
    for key in ("scenario", "world", "reward"):
        if not isinstance(data[key], dict):
            from drlth.config import to_dict

            data[key] = to_dict(data[key])
    if "extra_obs" in data:
        data["extra_obs"] = list(data["extra_obs"])
    return load_dataclass(EnvConfig, data)


class EnvCore:
    """E environments: world + reward + history, without autoreset.

    :param config: the environment definition.
    :param num_envs: E.
    """

    def __init__(self, config: EnvConfig, num_envs: int) -> None:
        self.config = config
        self.num_envs = E = int(num_envs)
        wc = config.world
        self.world = World(config.scenario, E, wc, SensorConfig())
        check_route_fits(self.world.town, config.scenario)  # a clear error, not failed resets
        self.reward = RewardTracker(E, config.reward, wc.control_dt)
        T = config.history
        # the observation stacks [E, T, Y, X], oldest first, updated in place
        self.fpv_history = FrameHistory.allocate(E, T, (84, 84), np.uint8)
        self.bev_history = FrameHistory.allocate(E, T, (64, 64), np.uint8)
        R = self.world.sensor_config.beams
        self._fpv_now = np.zeros((E, 84, 84), np.uint8)
        self._bev_now = np.zeros((E, 64, 64), np.uint8)
        self._ranges = np.zeros((E, R), np.float32)
        self.rngs: list[np.random.Generator] = [np.random.default_rng(i) for i in range(E)]
        self.episode_return = np.zeros(E, np.float64)
        self.sensors_on = True
        """Render the sensors (``drlth bench sim --no-sensors`` turns it off)."""
        self.learned: LearnedPerception | None = None
        """The networks of ``perception: learned`` (None: geometric masks)."""
        if config.perception == "learned":
            self.learned = LearnedPerception(self.world, config.learned, (84, 84), (64, 64))
        self.lidar_range = float(self.world.sensor_config.lidar_range)
        self.single_observation_space = self._observation_space()
        low, high = action_limits(wc)
        self.single_action_space = spaces.Box(low=low, high=high, dtype=np.float32)

    @property
    def fpv(self) -> np.ndarray:
        """The FPV stacks [E, T, 84, 84] uint8, oldest first (the history's own buffer)."""
        return self.fpv_history.window

    @property
    def bev(self) -> np.ndarray:
        """The BEV stacks [E, T, 64, 64] uint8, oldest first (the history's own buffer)."""
        return self.bev_history.window

    def _observation_space(self) -> spaces.Dict:
        T = self.config.history
        d: dict[str, spaces.Space] = {
            "fpv": spaces.Box(0, 1, (T, 84, 84), np.uint8),
            "bev": spaces.Box(0, 1, (T, 64, 64), np.uint8),
            "velocity": spaces.Box(*action_limits(self.config.world), dtype=np.float32),
            "goal": spaces.Box(
                np.array([0.0, -1.0, -1.0], np.float32),
                np.array([np.inf, 1.0, 1.0], np.float32),
                dtype=np.float32,
            ),
        }
        if "ranges" in self.config.extra_obs:
            R = self.world.sensor_config.beams
            d["ranges"] = spaces.Box(0.0, self.lidar_range, (R,), np.float32)
        if "agents" in self.config.extra_obs:
            d["agents"] = spaces.Box(-np.inf, np.inf, (AGENTS_K, 7), np.float32)
        return spaces.Dict(d)

    # ----------------------------------------------------------------- reset

    def seed_env(self, e: int, seed: int | None) -> None:
        """Give env ``e`` a fresh generator (``None``: from OS entropy)."""
        from gymnasium.utils import seeding

        self.rngs[e] = seeding.np_random(seed)[0]

    def reset_envs(self, envs: np.ndarray) -> None:
        """Start new episodes in ``envs`` and fill their history with the first frame."""
        w = self.world
        for e in envs:
            w.reset_env(int(e), self.rngs[int(e)])
        w._pack_primitives()
        envs = np.asarray(envs, np.int64)
        if len(envs) == self.num_envs:
            self._sense()
        elif len(envs):
            # only the new episodes need a first frame: the others were sensed this step
            w.sense_subset(envs, self._fpv_now, self._bev_now, self._ranges)
        if self.learned is not None and self.sensors_on:
            self.learned.sense(w, envs, self._fpv_now, self._bev_now)
        # DESIGN.md: the history is padded by repeating the first frame
        self.fpv_history.restart_inplace(envs, self._fpv_now[envs])
        self.bev_history.restart_inplace(envs, self._bev_now[envs])
        d = w.goal_robot_frame()[:, 0]
        self.reward.reset(envs, d[envs].astype(np.float64))
        self.episode_return[envs] = 0.0

    def _sense(self) -> None:
        if self.sensors_on:
            self.world.sense(self._fpv_now, self._bev_now, self._ranges)

    def _sense_buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Where a step renders the sensors (``None``: not at all, see ``sensors_on``)."""
        return (self._fpv_now, self._bev_now, self._ranges) if self.sensors_on else None

    # ----------------------------------------------------------------- step

    def check_action(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Validate [E, 2] actions: NaN/Inf raise, out-of-bounds values are clipped and flagged."""
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2):
            raise SensorDataError(f"actions must have shape ({self.num_envs}, 2), got {a.shape}")
        if not np.isfinite(a).all():
            raise SensorDataError("action holds NaN or infinite values; refusing to step")
        lo = self.single_action_space.low.astype(np.float64)
        hi = self.single_action_space.high.astype(np.float64)
        clipped = np.clip(a, lo, hi)
        return clipped, np.any(clipped != a, axis=1)

    def step(self, actions: np.ndarray):
        """One control step of every env. Returns (rewards, terminated, truncated, info arrays)."""
        a, was_clipped = self.check_action(actions)
        w = self.world
        target = w.goal_world()  # [E, 2] the step's target (before a subgoal switch)
        out = w.step(a, sense_into=self._sense_buffers())
        if self.learned is not None and self.sensors_on:
            self.learned.sense(w, None, self._fpv_now, self._bev_now)
        self.fpv_history.push_inplace(self._fpv_now)
        self.bev_history.push_inplace(self._bev_now)
        collided = out.collision != NO_COLLISION
        # Eq. 4 on reaching: closest approach to the reached target on the robot's heading
        rel = target - w.robot_pose[:, :2]  # [E, 2] world frame
        cy, sy = np.cos(w.robot_pose[:, 2]), np.sin(w.robot_pose[:, 2])
        d = np.hypot(rel[:, 0], rel[:, 1])
        along = cy * rel[:, 0] + sy * rel[:, 1]  # [m] robot frame, ahead > 0
        lateral = -sy * rel[:, 0] + cy * rel[:, 1]
        safe = np.maximum(d, 1e-12)
        approach = closest_approach(d, along / safe, lateral / safe)
        terms = self.reward.step(
            out.d_target,
            out.switched,
            out.d_target_new,
            collided,
            out.wrong_way,
            w.robot_v,
            w.robot_w,
            out.u,
            reached=out.switched | out.success,
            approach=approach,
        )
        reward = total(terms)
        success = out.success & ~collided
        terminated = collided | success
        truncated = (~terminated) & (w.time >= w.time_limit - 1e-9)
        self.episode_return += reward
        outcome = _OUTCOME_NAMES[
            np.where(success, 1, np.where(collided, 2, np.where(truncated, 3, 0)))
        ]  # OUTCOMES[code]
        info: dict[str, Any] = {
            "pose": w.robot_pose.copy(),
            "v": w.robot_v.copy(),
            "w": w.robot_w.copy(),
            "t": w.time.copy(),
            "collision": _COLLISION_NAMES[out.collision],
            "is_success": success,
            "outcome": outcome,
            "min_ped_dist": out.min_ped_dist,
            "goal_world": w.goal_world(),
            "action_clipped": was_clipped,
            "episode_return": self.episode_return.copy(),
            "weather": _WEATHER_NAMES[w.weather],
        }
        for k in TERMS:
            info[f"r_{k}"] = terms[k]
        return reward.astype(np.float64), terminated, truncated, info

    def observations(self, envs: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Batched observations [E, ...], or of the environments ``envs`` only [len(envs),
        ...] in that order (fresh arrays, safe to keep)."""
        w = self.world
        if envs is None:
            obs = {
                "fpv": self.fpv.copy(),
                "bev": self.bev.copy(),
                "velocity": np.stack([w.robot_v, w.robot_w], axis=1).astype(np.float32),
                "goal": w.goal_robot_frame(),
            }
        else:
            obs = {
                "fpv": self.fpv[envs],
                "bev": self.bev[envs],
                "velocity": np.stack([w.robot_v[envs], w.robot_w[envs]], axis=1).astype(np.float32),
                "goal": w.goal_robot_frame()[envs],
            }
        if "ranges" in self.config.extra_obs:
            r = self._ranges if envs is None else self._ranges[envs]
            obs["ranges"] = np.minimum(r, self.lidar_range).astype(np.float32)
        if "agents" in self.config.extra_obs:
            a = w.agents_robot_frame(AGENTS_K, self.lidar_range)
            obs["agents"] = a if envs is None else a[envs]
        return obs


def obs_index(obs: dict[str, np.ndarray], e: int) -> dict[str, np.ndarray]:
    """Observation of env ``e`` out of a batch."""
    return {k: v[e] for k, v in obs.items()}


def info_index(info: dict[str, Any], e: int) -> dict[str, Any]:
    """Info of env ``e`` out of a batch, with Python scalars where possible."""
    out = {}
    for k, v in info.items():
        x = v[e]
        if isinstance(x, np.generic):
            x = x.item()
        out[k] = x
    return out


def scenario_replace(cfg: EnvConfig, **kw) -> EnvConfig:
    """A copy of ``cfg`` with scenario fields replaced."""
    return replace(cfg, scenario=replace(cfg.scenario, **kw))
