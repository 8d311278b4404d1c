"""Typed, frozen configuration of RGL (acting, imitation warm start, value learning).

RGL's paper values are marked *paper*; scaled-down or adapted values *decision*.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from drlth.envs.robot import V_MAX, W_MAX
from drlth.errors import ConfigError
from drlth.models.baselines.rgl import RGLNetConfig


@dataclass(frozen=True)
class RGLActConfig:
    """The discrete action set, the lookahead and its reward estimate r_hat."""

    speeds: int = 5
    """Exponentially spaced speeds in (0, v_max] (*paper*: 5)."""
    rotations: int = 16
    """Angular velocities evenly spaced in [-w_max, w_max] (*paper*: 16 headings)."""
    v_max: float = V_MAX
    """Top speed [m/s] (the env's bound, :mod:`drlth.envs.robot`)."""
    w_max: float = W_MAX
    """Angular-velocity bound [rad/s] (the env's bound)."""
    v_pref: float = 2.0
    """Preferred speed in gamma_bar = gamma^(dt v_pref) [m/s]."""
    gamma: float = 0.9
    """*paper*: discount per unit of dt * v_pref."""
    control_dt: float = 0.1
    """Env control period [s]."""
    action_repeat: int = 2
    """Control steps each decision is held (*decision*: 0.2 s, RGL's 0.25 s rounded to the
    control period)."""
    propagation: Literal["constant_velocity", "predictor"] = "constant_velocity"
    """How agents move in the lookahead (*decision*: constant velocity; see docs/BASELINES.md)."""
    edge_rays: int = 16
    """Road-edge points taken from the BEV (*departure*; 0 = RGL's agents-only graph)."""
    robot_radius: float = 1.43
    """Robot radius feature [m] (disc circumscribing the 2.2 x 1.5 m box, as the ORCA robot)."""
    progress_scale: float = 3.0
    """r_hat weight of the progress d_g - d_g' (the env's R_d1 accumulates over its 0.5 s
    refresh, worth about 3x the per-step progress at 0.1 s)."""
    collision_reward: float = -10.0
    """r_hat on a predicted collision (env's R_c)."""
    time_reward: float = -0.1
    """r_hat per control step (env's R_time)."""
    clearance_m: float = 0.1
    """Extra margin of the predicted-collision test [m]."""

    def __post_init__(self) -> None:
        if self.speeds < 1 or self.rotations < 1 or self.action_repeat < 1:
            raise ConfigError("rgl.act.speeds, rotations and action_repeat must be >= 1")
        if not 0.0 < self.gamma <= 1.0:
            raise ConfigError(f"rgl.act.gamma={self.gamma}: must be in (0, 1]")
        if self.v_max <= 0 or self.w_max <= 0 or self.control_dt <= 0:
            raise ConfigError("rgl.act.v_max, w_max and control_dt must be positive")
        if self.propagation not in ("constant_velocity", "predictor"):
            raise ConfigError(f"rgl.act.propagation={self.propagation!r}: unknown")
        if self.edge_rays < 0:
            raise ConfigError("rgl.act.edge_rays must be >= 0")

    @property
    def decision_dt(self) -> float:
        """Seconds between decisions."""
        return self.control_dt * self.action_repeat

    @property
    def gamma_bar(self) -> float:
        """Discount of one decision: gamma^(decision_dt * v_pref)."""
        return self.gamma ** (self.decision_dt * self.v_pref)


@dataclass(frozen=True)
class RGLImitationConfig:
    """Imitation warm start: regress V on demonstrations' discounted returns (*paper*: 2,000
    ORCA episodes, 50 epochs, Adam 1e-3; scaled down here)."""

    planner: str = "dwa"
    """Demonstrator: a drlth.planners name (``dwa`` or ``orca``)."""
    env_steps: int = 8000
    """Control steps of demonstrations over all envs (*decision*)."""
    epochs: int = 20
    """Passes over the demonstrations."""
    learning_rate: float = 1.0e-3
    """Adam learning rate (*paper*)."""
    batch_size: int = 100
    """Samples per gradient step (*paper*: 100)."""


@dataclass(frozen=True)
class RGLValueLearningConfig:
    """DQN-style value learning with a target network (*paper*: 10k episodes, batch 100,
    replay 1e5, target update every 1,000 episodes, epsilon 0.5 -> 0.1 over 4,000 episodes;
    counted here in decisions and scaled down)."""

    env_steps: int = 40960
    """Control steps over all envs (the same budget as the PPO baselines' short runs)."""
    learning_rate: float = 1.0e-3
    """Adam learning rate."""
    batch_size: int = 100
    """*paper*."""
    replay_size: int = 50000
    """Replay capacity in transitions (*decision*, paper 1e5)."""
    train_every: int = 1
    """Gradient steps are taken every this many decision steps."""
    gradient_steps: int = 2
    """Gradient steps per training point."""
    target_update: int = 250
    """Decision steps between target-network copies."""
    epsilon_start: float = 0.5
    """*paper*."""
    epsilon_end: float = 0.1
    """*paper*."""
    epsilon_decay_fraction: float = 0.4
    """Share of the budget over which epsilon decays linearly (*paper*: 4k of 10k)."""
    warmup: int = 500
    """Transitions in the replay before learning starts."""


@dataclass(frozen=True)
class RGLConfig:
    """A whole RGL run (``algo: rgl`` of a ``drlth train`` config)."""

    algo: Literal["rgl"] = "rgl"
    """The training algorithm (:mod:`drlth.rl.algorithms`)."""
    seed: int = 0
    """Seeds env resets, exploration and minibatch order."""
    env_id: str = "DRLTH/Town02-Stage1-v0"
    """Training environment (stage 1 of the curriculum)."""
    num_envs: int = 8
    """Environments stepped together."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Extra keyword arguments of drlth.envs.make_vec."""
    net: RGLNetConfig = field(default_factory=RGLNetConfig)
    """Network sizes."""
    act: RGLActConfig = field(default_factory=RGLActConfig)
    """Action set and lookahead."""
    imitation: RGLImitationConfig = field(default_factory=RGLImitationConfig)
    """Warm start."""
    rl: RGLValueLearningConfig = field(default_factory=RGLValueLearningConfig)
    """Value learning."""
    torch_threads: int = 1
    """torch.set_num_threads (0: leave torch's default)."""
    log_every: int = 100
    """Decision steps between progress rows."""

    def __post_init__(self) -> None:
        if self.num_envs < 1:
            raise ConfigError("rgl.num_envs must be >= 1")
