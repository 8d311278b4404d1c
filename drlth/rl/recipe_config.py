"""Typed config of the one-command training recipe (``TrainConfig.recipe``, issue 13 item 4).

The recipe runs, in this order, the phases of :data:`PHASES`: teacher demonstrations,
behaviour cloning, DAgger rounds, PPO on the first curriculum stage, PPO on the second
(:mod:`drlth.rl.recipe` runs them). Each phase has its own work budget (steps, epochs,
rounds) and a share of the recipe's wall-time budget; every field below is a *decision* of
ours (the paper trains from scratch with PPO), its default the value of the first shipped
policy's commands (docs/TRAINING.md) unless said otherwise.

Wall time: ``max_minutes`` (or ``drlth train --max-minutes``) is split over the enabled
phases by their ``time_share`` (divided by the shares' sum). The deadlines are cumulative:
phase k must end by the start of the recipe plus the shares of phases 1..k, so time a phase
does not use passes to the next ones. A phase stops at its next natural boundary once past
its deadline (BC: an epoch; DAgger: a round; PPO: an update), after at least one of them;
demonstrations always collect their full ``steps`` (everything after needs them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from drlth.errors import ConfigError

#: The recipe's phases, in the order they run.
PHASES = ("demos", "bc", "dagger", "ppo_stage1", "ppo_stage2")

#: Keys a PPO phase may not override: the recipe sets them, or they must stay the same across
#: phases for the weights to carry over.
FORBIDDEN_OVERRIDES = (
    "recipe",
    "total_timesteps",
    "init_weights",
    "model",
    "history",
    "curriculum.stages",
    "curriculum.start_stage",
)


def _share(where: str, value: float) -> None:
    if not (value >= 0 and math.isfinite(value)):
        raise ConfigError(f"{where}.time_share must be a finite number >= 0, got {value}")


def _noise(where: str, value: tuple[float, float]) -> None:
    if not all(v >= 0 and math.isfinite(v) for v in value):
        raise ConfigError(f"{where} must be two finite numbers >= 0, got {list(value)}")


def _probability(where: str, value: float) -> None:
    if isinstance(value, bool) or not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
        raise ConfigError(f"{where} must be a number in [0, 1], got {value!r}")


def _env_ids(where: str, value) -> None:
    if value is None:
        return
    if not value or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(f"{where} must be null or a non-empty list of env ids, got {value!r}")


@dataclass(frozen=True)
class DemosPhase:
    """Phase 1: the privileged teacher (:mod:`drlth.rl.teacher`) drives the first curriculum
    stage with DART noise (Laskey et al. 2017); the labels are its clean actions."""

    enabled: bool = True
    """Run this phase (off: no demonstrations, so ``bc`` and ``dagger`` must be off too)."""
    steps: int = 12_288
    """Control steps per env (``num_envs`` envs): 12,288 x 8 = 98,304 samples, as shipped."""
    noise_std: tuple[float, float] = (0.2, 0.2)
    """DART noise std on (v, w) of the executed action."""
    env_ids: tuple[str, ...] | None = None
    """Env ids driven, the ``num_envs`` envs split evenly over them in this order (null:
    the first curriculum stage only). *Decision*: ``configs/drlth_town02.yaml`` drives
    Task 1 and Task 2, so that the student sees crowds before PPO's stage 2."""
    time_share: float = 0.15
    """Share of the recipe's wall-time budget (module docstring)."""

    def __post_init__(self) -> None:
        if self.steps < 1:
            raise ConfigError(f"recipe.demos.steps must be >= 1, got {self.steps}")
        _noise("recipe.demos.noise_std", self.noise_std)
        _env_ids("recipe.demos.env_ids", self.env_ids)
        _share("recipe.demos", self.time_share)


@dataclass(frozen=True)
class BCPhase:
    """Phase 2: fit the network's mean to the teacher's labels and its value to the
    demonstrations' discounted returns (:func:`drlth.rl.bc.fit_bc`), from a seeded init."""

    enabled: bool = True
    """Run this phase."""
    epochs: int = 5
    """Passes over the demonstrations."""
    learning_rate: float = 5.0e-4
    """Adam learning rate."""
    log_std: float = -1.5
    """Log-std written into the cloned model (PPO phases may replace it, ``init_log_std``)."""
    mirror: float = 0.0
    """Probability that a minibatch chunk is mirrored left to right
    (:func:`drlth.rl.augment.mirror_batch`); 0: no augmentation."""
    time_share: float = 0.2
    """Share of the recipe's wall-time budget."""

    def __post_init__(self) -> None:
        if self.epochs < 1:
            raise ConfigError(f"recipe.bc.epochs must be >= 1, got {self.epochs}")
        if not self.learning_rate > 0:
            raise ConfigError(f"recipe.bc.learning_rate must be > 0, got {self.learning_rate}")
        if not -6.0 <= self.log_std <= 1.0:
            raise ConfigError(f"recipe.bc.log_std must be in [-6, 1], got {self.log_std}")
        _probability("recipe.bc.mirror", self.mirror)
        _share("recipe.bc", self.time_share)


@dataclass(frozen=True)
class DaggerPhase:
    """Phase 3: DAgger (Ross et al. 2011). Round r: the current model drives (mean action +
    ``noise_std``), the teacher labels the states it visits, and the model is refitted on
    the demonstrations plus every round's data so far."""

    enabled: bool = True
    """Run this phase."""
    rounds: int = 2
    """Number of rounds."""
    steps: tuple[int, ...] = (4096, 8192)
    """Student control steps per env of each round; the last value repeats for later rounds."""
    epochs: int = 2
    """Passes over the aggregated data per round."""
    learning_rate: float = 2.0e-4
    """Adam learning rate of each round's fit (a fresh Adam per round)."""
    noise_std: tuple[float, float] = (0.05, 0.05)
    """Noise std on (v, w) of the student's executed action."""
    mirror: float = 0.0
    """Probability that a chunk of each refit's minibatches is mirrored left to right
    (:func:`drlth.rl.augment.mirror_batch`); 0: no augmentation."""
    hand_on: str = "best"
    """The model the phase hands on to PPO: ``best``, the round of the highest validation
    SR (ties: the later), or ``last``, the last round. *Decision*: the first 90-minute run's
    round 2 validated at 0.625 after round 1's 0.9 (20 episodes per task), and PPO started
    from round 2."""
    env_ids: tuple[str, ...] | None = None
    """Env ids driven, the ``num_envs`` envs split evenly over them in this order (null:
    the first curriculum stage only). *Decision*: ``configs/drlth_town02.yaml`` drives
    Task 1 and Task 2, so that the student sees crowds before PPO's stage 2."""
    time_share: float = 0.3
    """Share of the recipe's wall-time budget."""

    def __post_init__(self) -> None:
        if self.rounds < 1 or self.epochs < 1:
            raise ConfigError("recipe.dagger.rounds and recipe.dagger.epochs must be >= 1")
        if not self.steps or any(s < 1 for s in self.steps):
            raise ConfigError(
                f"recipe.dagger.steps must be a non-empty list of integers >= 1, got "
                f"{list(self.steps)}"
            )
        if not self.learning_rate > 0:
            raise ConfigError(f"recipe.dagger.learning_rate must be > 0, got {self.learning_rate}")
        _noise("recipe.dagger.noise_std", self.noise_std)
        _probability("recipe.dagger.mirror", self.mirror)
        if self.hand_on not in ("best", "last"):
            raise ConfigError(f"recipe.dagger.hand_on must be best or last, got {self.hand_on!r}")
        _env_ids("recipe.dagger.env_ids", self.env_ids)
        _share("recipe.dagger", self.time_share)

    def round_steps(self, r: int) -> int:
        """Steps per env of round ``r`` (1-based)."""
        return self.steps[min(r, len(self.steps)) - 1]


@dataclass(frozen=True)
class PPOPhase:
    """Phases 4 and 5: a PPO run (:class:`drlth.rl.trainer.Trainer`) from the previous phase's
    model. Its config is the run's own (every top-level key but ``recipe``) with ``overrides``
    merged in (mappings key by key), ``total_timesteps = timesteps``, ``init_weights`` the
    previous model, and, for stage 2, ``curriculum.start_stage: 1``.

    ``ppo_stage1`` trains on the first curriculum stage and ends early once the curriculum's
    promotion rule holds (``curriculum.promote_on`` etc.); ``ppo_stage2`` starts in the second
    stage (with its Task-1 share, ``curriculum.stage2_task1_fraction``)."""

    enabled: bool = True
    """Run this phase."""
    timesteps: int = 100_000
    """Env steps of the phase (all envs)."""
    time_share: float = 0.15
    """Share of the recipe's wall-time budget."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """TrainConfig keys for this phase only, e.g. ``{ppo: {imitation_coef: 0.5}}``; not
    :data:`FORBIDDEN_OVERRIDES`."""

    def check(self, where: str) -> None:
        """Raise a ConfigError naming ``where`` (``recipe.ppo_stage1``) for a bad value."""
        if self.timesteps < 1:
            raise ConfigError(f"{where}.timesteps must be >= 1, got {self.timesteps}")
        _share(where, self.time_share)
        for key in FORBIDDEN_OVERRIDES:
            head, _, sub = key.partition(".")
            value = self.overrides.get(head)
            if (not sub and head in self.overrides) or (
                sub and isinstance(value, dict) and sub in value
            ):
                raise ConfigError(
                    f"{where}.overrides.{key} cannot be overridden per phase (the recipe sets "
                    f"it, or it must be the same in every phase); forbidden: "
                    f"{', '.join(FORBIDDEN_OVERRIDES)}"
                )


def _stage2_default() -> PPOPhase:
    return PPOPhase(timesteps=100_000, time_share=0.2)


@dataclass(frozen=True)
class SelectionConfig:
    """Checkpoint selection (:mod:`drlth.rl.recipe`): the deterministic policy plays
    ``episodes`` validation episodes (seeds 990,000 + ``seed_offset`` + i, the tuning range of
    ``drlth eval --split tuning``, never evaluation seeds) after each model-producing phase,
    after each DAgger round and every ``every_updates`` PPO updates; ``best/`` is the model
    of the highest validation SR (ties: the later one), ``final/`` the last one."""

    episodes: int = 20
    """Validation episodes per env id (20, as a cell of Table II and the curriculum's)."""
    seed_offset: int = 0
    """First validation seed = 990,000 + this."""
    every_updates: int = 20
    """PPO updates between the selection's own validations. A validation the curriculum runs
    on the same env, episodes and seeds (``curriculum.validation_*``) counts too, at no cost.
    (A validation of 20 Task 1 episodes costs about as many env steps as 10 updates of
    8 x 128, docs/DECISIONS.md; every 20 keeps it under a third.)"""
    env_ids: tuple[str, ...] | None = None
    """Env ids validated on, SR averaged over them (null: the first curriculum stage, the
    task the shipped policy is evaluated on; a stage-2 SR is not comparable with it)."""

    def __post_init__(self) -> None:
        if self.episodes < 1 or self.every_updates < 1:
            raise ConfigError(
                "recipe.selection.episodes and recipe.selection.every_updates must be >= 1"
            )
        if self.seed_offset < 0 or self.seed_offset + self.episodes > 10_000:
            raise ConfigError(
                "recipe.selection: seed_offset + episodes must stay in the validation range "
                f"(<= 10000), got {self.seed_offset} + {self.episodes}"
            )
        if self.env_ids is not None and not self.env_ids:
            raise ConfigError("recipe.selection.env_ids must name at least one env id, or be null")


@dataclass(frozen=True)
class RecipeConfig:
    """The one-command recipe: phases, budgets and checkpoint selection (module docstring)."""

    max_minutes: float | None = None
    """Wall-time budget of the whole recipe (null: step budgets only); ``drlth train
    --max-minutes`` replaces it."""
    demos: DemosPhase = field(default_factory=DemosPhase)
    """Phase 1."""
    bc: BCPhase = field(default_factory=BCPhase)
    """Phase 2."""
    dagger: DaggerPhase = field(default_factory=DaggerPhase)
    """Phase 3."""
    ppo_stage1: PPOPhase = field(default_factory=PPOPhase)
    """Phase 4."""
    ppo_stage2: PPOPhase = field(default_factory=_stage2_default)
    """Phase 5."""
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    """Checkpoint selection."""

    def __post_init__(self) -> None:
        if self.max_minutes is not None and not (
            self.max_minutes > 0 and math.isfinite(self.max_minutes)
        ):
            raise ConfigError(f"recipe.max_minutes must be > 0 or null, got {self.max_minutes}")
        self.ppo_stage1.check("recipe.ppo_stage1")
        self.ppo_stage2.check("recipe.ppo_stage2")
        if not self.demos.enabled and (self.bc.enabled or self.dagger.enabled):
            raise ConfigError(
                "recipe.demos.enabled is false but recipe.bc or recipe.dagger is on: both "
                "need the teacher's demonstrations"
            )
        if not any(self.phase(p).enabled for p in PHASES if p != "demos"):
            raise ConfigError("recipe: no phase that makes a model is enabled")
        if self.max_minutes is not None and self.total_share() <= 0:
            raise ConfigError("recipe: the enabled phases' time_share values sum to 0")

    def phase(self, name: str):
        """The config of phase ``name``."""
        return getattr(self, name)

    def enabled_phases(self) -> tuple[str, ...]:
        """Enabled phases, in order."""
        return tuple(p for p in PHASES if self.phase(p).enabled)

    def total_share(self) -> float:
        """Sum of the enabled phases' ``time_share``."""
        return sum(self.phase(p).time_share for p in self.enabled_phases())
