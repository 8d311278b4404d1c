"""Typed, frozen configuration of a training run (loaded strictly from YAML).

Defaults are the paper's PPO hyperparameters (Sec. IV-A, "PPO"): Adam with
learning rate 1e-4, discount 0.99, GAE lambda 0.95, batch 256, entropy
coefficient 0.01, clip 0.1. Values the paper does not give are marked
*decision*.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from drlth.errors import ConfigError
from drlth.rl.recipe_config import RecipeConfig


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters."""

    learning_rate: float = 1.0e-4
    """Adam learning rate (paper)."""
    gamma: float = 0.99
    """Discount factor (paper)."""
    gae_lambda: float = 0.95
    """GAE lambda (paper)."""
    minibatch_size: int = 256
    """Samples per gradient step (paper's "batch size 256")."""
    ent_coef: float = 0.01
    """Entropy coefficient (paper)."""
    clip_range: float = 0.1
    """PPO ratio clip epsilon, Eq. 1 (paper)."""
    n_steps: int = 256
    """Rollout length per environment (*decision*)."""
    n_epochs: int = 4
    """Passes over each rollout (*decision*)."""
    chunk_len: int = 32
    """Contiguous time steps per minibatch chunk; each chunk encodes chunk_len + T - 1
    frames for chunk_len samples (DESIGN.md section 5; *decision*)."""
    vf_coef: float = 0.5
    """Value-loss coefficient (*decision*, as SB3)."""
    max_grad_norm: float = 0.5
    """Global gradient-norm clip (*decision*, as SB3)."""
    target_kl: float | None = None
    """Stop the epoch loop when approx. KL exceeds 1.5 * target_kl (off when null)."""
    normalize_advantage: bool = True
    """Normalise advantages per minibatch (mean 0, std 1)."""
    imitation_coef: float = 0.0
    """Initial weight of the imitation term (kickstarting / DAPG style, *decision*, issue
    13): ``imitation_coef * imitation_decay ** update`` times the squared distance of the
    policy mean to the privileged teacher's action (:mod:`drlth.rl.teacher`) on PPO's own
    states, in units of the action half-range; dropped once it falls below 1 % of its start.
    0 (default): off. Needs an env whose simulator the teacher can read."""
    imitation_decay: float = 0.95
    """Factor on the imitation weight per update (0.95: 1 % after 90 updates)."""
    imitation_min: float = 0.0
    """Floor of the imitation weight: the decay stops here instead of switching the term off
    (*decision*, issue 13: with the term gone, PPO stage 2 drifted off the road; a floor keeps
    the teacher as an anchor, as DAPG keeps its demonstration term). 0: the term ends once it
    falls below 1 % of its start. Must not exceed ``imitation_coef``."""
    normalize_returns: bool = True
    """Divide the learner's rewards by the running std of the discounted return
    (:mod:`drlth.rl.normalize`, SB3's ``VecNormalize(norm_reward=True)``); value targets and
    advantages are then in scaled units, while logs, episode returns and evaluation keep the
    true reward (*decision*, issue 13: unscaled returns of tens made the value loss dominate
    the shared trunk's gradient, docs/TRAINING.md)."""

    def __post_init__(self) -> None:
        if self.n_steps % self.chunk_len:
            raise ConfigError(
                f"ppo.n_steps ({self.n_steps}) must be a multiple of ppo.chunk_len "
                f"({self.chunk_len})"
            )
        if self.minibatch_size % self.chunk_len:
            raise ConfigError(
                f"ppo.minibatch_size ({self.minibatch_size}) must be a multiple of "
                f"ppo.chunk_len ({self.chunk_len})"
            )
        for name in ("learning_rate", "clip_range", "max_grad_norm"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"ppo.{name} must be > 0, got {getattr(self, name)}")
        if not (0 < self.gamma <= 1 and 0 <= self.gae_lambda <= 1):
            raise ConfigError("ppo.gamma must be in (0, 1] and ppo.gae_lambda in [0, 1]")
        if self.imitation_coef < 0 or not 0.0 < self.imitation_decay <= 1.0:
            raise ConfigError("ppo.imitation_coef must be >= 0 and ppo.imitation_decay in (0, 1]")
        if not 0.0 <= self.imitation_min <= self.imitation_coef:
            raise ConfigError(
                f"ppo.imitation_min ({self.imitation_min}) must be in [0, ppo.imitation_coef "
                f"({self.imitation_coef})]"
            )
        if self.n_epochs < 1 or self.chunk_len < 1:
            raise ConfigError("ppo.n_epochs and ppo.chunk_len must be >= 1")


@dataclass(frozen=True)
class CurriculumConfig:
    """The paper's two-stage curriculum: conventional scenarios, then crowded ones.

    Promotion rule (*decision*): move from stage k to k+1 once at least ``min_steps`` env
    steps were spent in stage k and the success rate is >= ``promote_sr``: by default
    (``promote_on: validation``) the deterministic policy's over ``validation_episodes``
    episodes of the validation seeds (990,000-999,999), run every ``validation_every``
    updates; with ``promote_on: rolling`` the stochastic training policy's over the last
    ``window`` finished episodes of stage k. Whatever the success rate, a stage is left
    after ``max_steps`` env steps (when set). The last stage runs until ``total_timesteps``.
    """

    stages: tuple[str, ...] = ("DRLTH/Town02-Stage1-v0", "DRLTH/Town02-Stage2-v0")
    """Env ids, in order."""
    promote_sr: float = 0.8
    """Rolling success rate needed to move on."""
    window: int = 100
    """Number of most recent episodes of the stage in the rolling success rate."""
    min_steps: int = 100_000
    """Env steps to spend in a stage before promotion is considered."""
    max_steps: int | None = None
    """Env steps after which a stage is left whatever its success rate (null: never)."""
    promote_on: Literal["validation", "rolling"] = "validation"
    """Which success rate promotes (*decision*, issue 13): ``validation``, the deterministic
    policy's on validation seeds (what evaluation measures; the stochastic policy's rolling
    SR is lower by its noise and lags by ``window`` episodes); ``rolling``, the first
    build's rule."""
    validation_episodes: int = 20
    """Deterministic episodes per validation (*decision*: 20, as a cell of Table II)."""
    validation_every: int = 10
    """Updates between validations once ``min_steps`` are spent in the stage (*decision*: a
    validation of 20 Task 1 episodes costs about as many env steps as 10 updates of 8 x 128)."""
    validation_seed_offset: int = 0
    """First validation seed = 990,000 + this (``drlth eval --split tuning`` seeds)."""
    stage2_task1_fraction: float = 0.25
    """Share of the envs that keep running the first stage's scenario in later stages,
    ``round(fraction * num_envs)`` of them (*decision*, issue 13: without it PPO unlearned
    Task 1 in the crowded stage, docs/TRAINING.md). 0 turns it off."""
    start_stage: int = 0
    """Stage (index into ``stages``) a new run starts in; the one-command recipe's
    ``ppo_stage2`` phase starts in 1 (:mod:`drlth.rl.recipe`)."""

    def __post_init__(self) -> None:
        if not self.stages:
            raise ConfigError("curriculum.stages must name at least one env id")
        if not 0 <= self.start_stage < len(self.stages):
            raise ConfigError(
                f"curriculum.start_stage must index curriculum.stages (0..{len(self.stages) - 1})"
                f", got {self.start_stage}"
            )
        if not 0.0 <= self.promote_sr <= 1.0:
            raise ConfigError(f"curriculum.promote_sr must be in [0, 1], got {self.promote_sr}")
        if self.window < 1:
            raise ConfigError("curriculum.window must be >= 1")
        if self.promote_on not in ("validation", "rolling"):
            raise ConfigError(
                f"curriculum.promote_on must be 'validation' or 'rolling', got {self.promote_on!r}"
            )
        if self.validation_episodes < 1 or self.validation_every < 1:
            raise ConfigError("curriculum.validation_episodes and validation_every must be >= 1")
        if not 0.0 <= self.stage2_task1_fraction < 1.0:
            raise ConfigError(
                f"curriculum.stage2_task1_fraction must be in [0, 1), got "
                f"{self.stage2_task1_fraction}"
            )


@dataclass(frozen=True)
class LogConfig:
    """What a run writes besides checkpoints."""

    csv: bool = True
    """progress.csv: one row per update."""
    tensorboard: bool = True
    """TensorBoard event files under tb/ (skipped with a warning if unavailable)."""
    progress_bar: bool = True
    """tqdm bar with return, SR, steps/s and ETA."""


@dataclass(frozen=True)
class TrainConfig:
    """A whole training run."""

    algo: Literal["ppo"] = "ppo"
    """The training algorithm (:mod:`drlth.rl.algorithms`): ``ppo`` for this config; an RGL
    run's config (``algo: rgl``) is :class:`drlth.rl.rgl.config.RGLConfig`."""
    seed: int = 0
    """Seeds the env resets, the model init, action noise and minibatch order."""
    total_timesteps: int = 2_000_000
    """Env steps over all environments and stages."""
    num_envs: int = 8
    """Environments stepped together."""
    history: int = 6
    """Frames per window, T (paper: 6)."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Extra keyword arguments of drlth.envs.make_vec."""
    model: dict[str, Any] = field(default_factory=lambda: {"name": "drlth"})
    """drlth.models.ModelConfig fields, checked strictly when the config is loaded (keys,
    types, ranges; ``drlth train`` also checks that the name is a registered model)."""
    teacher: dict[str, Any] = field(default_factory=dict)
    """:class:`drlth.rl.teacher.TeacherConfig` fields of the privileged teacher (the
    recipe's demonstrations and DAgger labels, PPO's imitation term), checked strictly when
    the config is loaded; empty (default): its defaults."""
    init_weights: str | None = None
    """Directory of a network (``config.json`` + ``model.safetensors``, a trainer checkpoint or
    a run) whose weights start a new run, e.g. the behaviour-cloning warm start of
    :mod:`drlth.rl.bc` (*decision*; null: random init). Its architecture must equal
    ``model``'s; ``log_std`` is taken from it too unless ``init_log_std`` is set. Ignored on
    resume."""
    init_log_std: float | tuple[float, float] | None = None
    """The policy's log-std at the start of a new run, one number for both actions or per
    action ``[v, w]``, e.g. ``[-1.0, -1.5]``; it replaces the log-std of ``init_weights``
    or of the random init (*decision*: a narrow noise around a cloned policy, docs/TRAINING.md;
    null: keep it). Ignored on resume."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    """PPO hyperparameters."""
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    """Stages and promotion rule."""
    checkpoint_every: int = 10
    """Updates between checkpoints (one is also written at the end)."""
    keep_checkpoints: int = 3
    """Most recent checkpoints kept on disk."""
    torch_threads: int = 0
    """torch.set_num_threads (0: leave torch's default)."""
    collect_threads: int = 1
    """torch threads while collecting rollouts (0: same as for the update). Acting encodes
    only ``num_envs`` frames per step, which runs fastest on one thread (*decision*,
    measured in docs/TRAINING.md)."""
    sim_threads: int = 1
    """Numba threads of the simulator's parallel kernels in the training process (0: Numba's
    default, one per core). *Decision*: 1. With a handful of envs per step the kernels' thread
    launches cost more than they save, and beside torch they oversubscribe the cores:
    ``drlth bench train`` measured 387 env steps/s with 1 and 35 with 2 on the 2-core machine
    (docs/TRAINING.md)."""
    precision: str = "fp32"
    """Numeric precision of the frame encoders (R-CNN, L-CNN), while acting and in the update:
    ``fp32`` or ``bf16`` (bfloat16 autocast; the rest of the network, the losses and the
    optimizer stay float32). *Decision*: fp32 by default; bf16 is a speed option for CPUs
    with native bfloat16 (AVX512-BF16 / AMX), measured in docs/TRAINING.md, and slow where
    bfloat16 is emulated."""
    log: LogConfig = field(default_factory=LogConfig)
    """Logging options."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where the network acts and learns: ``auto`` (CUDA when available, else the CPU),
    ``cpu`` or ``cuda`` (an error without CUDA). The simulator, the rollout storage and the
    action noise's generator stay on the CPU, so a seed gives the same actions on both."""
    critic_warmup_updates: int = 5
    """Updates that train the value head only (policy, log-std and shared layers frozen)
    after a start from ``init_weights`` and after each curriculum promotion (*decision*,
    issue 13: a cloned critic predicts unnormalised returns, and a new stage has new
    returns, so the first policy updates would follow a wrong critic's advantages). 0: off."""
    recipe: RecipeConfig | None = None
    """The one-command recipe (teacher demonstrations, behaviour cloning, DAgger, PPO stage 1,
    PPO stage 2; :mod:`drlth.rl.recipe`, docs/TRAINING.md). Null (default): ``drlth train``
    runs PPO alone on this config, as before the recipe existed."""

    def __post_init__(self) -> None:
        if not isinstance(self.model, dict):
            raise ConfigError(f"model must be a mapping of ModelConfig fields, got {self.model!r}")
        from drlth.config import load_dataclass
        from drlth.models.config import ModelConfig

        load_dataclass(ModelConfig, self.model, "model")  # strict: a bad key is an error now
        if not isinstance(self.teacher, dict):
            raise ConfigError(
                f"teacher must be a mapping of TeacherConfig fields, got {self.teacher!r}"
            )
        from drlth.rl.teacher import TeacherConfig

        load_dataclass(TeacherConfig, self.teacher, "teacher")
        if self.num_envs < 1 or self.total_timesteps < 1 or self.history < 1:
            raise ConfigError("num_envs, total_timesteps and history must be >= 1")
        if self.checkpoint_every < 1 or self.keep_checkpoints < 1:
            raise ConfigError("checkpoint_every and keep_checkpoints must be >= 1")
        if self.device not in ("auto", "cpu", "cuda"):
            raise ConfigError(f"device must be 'auto', 'cpu' or 'cuda', got {self.device!r}")
        if self.precision not in ("fp32", "bf16"):
            raise ConfigError(f"precision must be 'fp32' or 'bf16', got {self.precision!r}")
        if self.critic_warmup_updates < 0:
            raise ConfigError(
                f"critic_warmup_updates must be >= 0, got {self.critic_warmup_updates}"
            )
        if self.sim_threads < 0:
            raise ConfigError(f"sim_threads must be >= 0, got {self.sim_threads}")
        if self.init_log_std is not None:
            stds = (
                self.init_log_std if isinstance(self.init_log_std, tuple) else (self.init_log_std,)
            )
            if not all(-6.0 <= x <= 1.0 for x in stds):
                raise ConfigError(f"init_log_std must be in [-6, 1], got {self.init_log_std}")
        batch = self.num_envs * self.ppo.n_steps
        if batch % self.ppo.minibatch_size:
            raise ConfigError(
                f"num_envs * ppo.n_steps ({batch}) must be a multiple of "
                f"ppo.minibatch_size ({self.ppo.minibatch_size})"
            )
        if self.recipe is not None:
            r, L = self.recipe, self.ppo.chunk_len
            for key, steps in (("demos.steps", (r.demos.steps,)), ("dagger.steps", r.dagger.steps)):
                if any(s % L for s in steps):
                    raise ConfigError(
                        f"recipe.{key} ({', '.join(map(str, steps))}) must be multiples of "
                        f"ppo.chunk_len ({L}): the fit uses the PPO update's chunk minibatches"
                    )
            if r.dagger.enabled and not r.bc.enabled:
                raise ConfigError(
                    "recipe.dagger needs recipe.bc: its first student is the cloned model"
                )
            if self.recipe.ppo_stage2.enabled and len(self.curriculum.stages) < 2:
                raise ConfigError(
                    "recipe.ppo_stage2 needs a second curriculum stage (curriculum.stages); "
                    "set recipe.ppo_stage2.enabled: false for a one-stage curriculum"
                )
            for name in ("ppo_stage1", "ppo_stage2"):
                if self.recipe.phase(name).enabled:
                    phase_train_config(self, name)  # a bad override is an error now


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` merged in: mappings key by key, anything else replaced."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def phase_train_config(cfg: TrainConfig, name: str, init_weights: str | None = None) -> TrainConfig:
    """The TrainConfig of the recipe's PPO phase ``name`` (``ppo_stage1`` / ``ppo_stage2``):
    the run's config without ``recipe``, the phase's ``overrides`` merged in,
    ``total_timesteps`` its ``timesteps``, ``init_weights`` the given model and, for stage 2,
    ``curriculum.start_stage: 1`` (:class:`~drlth.rl.recipe_config.PPOPhase`).

    :raises ConfigError: naming ``recipe.<name>.overrides.<key>`` for a bad override.
    """
    from drlth.config import load_dataclass, to_dict

    phase = cfg.recipe.phase(name)
    data = _merge(to_dict(cfg), phase.overrides)
    data.update(recipe=None, total_timesteps=phase.timesteps, init_weights=init_weights)
    data["curriculum"] = dict(data["curriculum"], start_stage=1 if name == "ppo_stage2" else 0)
    where = f"recipe.{name}.overrides"
    try:
        return load_dataclass(TrainConfig, data, where)
    except ConfigError as exc:
        if where in str(exc):
            raise
        raise ConfigError(f"{where}: {exc}") from None
