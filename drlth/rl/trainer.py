"""A training run: PPO phases + curriculum + checkpoints + logs, resumable exactly.

Run directory layout::

    RUN/config.yaml        resolved TrainConfig
    RUN/progress.csv       one row per update
    RUN/tb/                TensorBoard events
    RUN/checkpoints/       update_XXXXXXXX/ checkpoints and the ``latest`` pointer

Exact resume: a checkpoint is written between rollouts and holds everything the
next update depends on: weights, Adam moments, the numpy (minibatch order) and
torch (action noise) generator states, the current observations, episode ages,
the embedding windows of the incremental encoder, the storage's carried-over
frames, the episode accumulators, the curriculum state, and the environment's
own state when the env offers ``get_state() / set_state(state)`` (a nested dict
of numpy arrays and JSON values). Without those two env methods a resumed run
starts fresh episodes from a seed derived from the update count (the learner is
still restored exactly) and a warning says so.
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

import drlth
from drlth.checkpoint import (
    find_latest,
    join_arrays,
    load_checkpoint,
    optimizer_from_flat,
    save_checkpoint,
    split_arrays,
)
from drlth.config import dump_yaml, load_dataclass, to_dict
from drlth.errors import CheckpointError, ConfigError
from drlth.rl.alloc import keep_freed_memory
from drlth.rl.config import TrainConfig
from drlth.rl.curriculum import Curriculum
from drlth.rl.logger import RunLogger
from drlth.rl.mixed import MixedVecEnv
from drlth.rl.normalize import ReturnNormalizer
from drlth.rl.ppo import (
    Episode,
    RolloutState,
    action_bounds,
    advantages,
    collect,
    refresh_history,
    update,
    value_parameters,
)
from drlth.rl.storage import FrameRolloutStorage
from drlth.rl.validation import ValidationResult, validate
from drlth.rl.vecinfo import REWARD_TERMS
from drlth.seeds import TRAIN_SEED_LIMIT, tuning_seeds
from drlth.sim import set_numba_threads

EnvFactory = Callable[..., Any]
ModelFactory = Callable[[dict], torch.nn.Module]


def default_env_factory(env_id: str, num_envs: int, seed: int, history: int, **kwargs):
    """``drlth.envs.make_vec`` (imported lazily)."""
    from drlth.envs import make_vec

    return make_vec(env_id, num_envs=num_envs, seed=seed, history=history, **kwargs)


def default_teacher_factory(env, config: dict[str, Any] | None = None):
    """The privileged teacher of the env (:func:`drlth.rl.teacher.make_teacher`), with the
    :class:`~drlth.rl.teacher.TeacherConfig` fields ``config`` (a TrainConfig's ``teacher``)."""
    from drlth.rl.teacher import TeacherConfig, make_teacher

    return make_teacher(env, load_dataclass(TeacherConfig, config or {}, "teacher"))


def default_model_factory(model_cfg: dict) -> torch.nn.Module:
    """``drlth.models.build_model`` of the strictly loaded ``ModelConfig``."""
    from drlth.models import ModelConfig, build_model

    return build_model(load_dataclass(ModelConfig, model_cfg, "model"))


def resolve_device(name: str) -> torch.device:
    """The torch device of ``TrainConfig.device`` (``auto``: CUDA when available).

    :raises ConfigError: for ``cuda`` without a usable CUDA device.
    """
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError(
            f"device: cuda was requested but CUDA is not available (torch {torch.__version__}, "
            f"built with CUDA {torch.version.cuda}); use device: cpu or auto"
        )
    if name not in ("cpu", "cuda"):
        raise ConfigError(f"device must be 'auto', 'cpu' or 'cuda', got {name!r}")
    return torch.device(name)


def _stage_seed(seed: int, stage: int, num_envs: int, restart: int = 0) -> int:
    """Reset seed of a stage's envs (env e gets this + e), inside the training range.

    (The first build used ``seed + 1_000_003 stage + 7919 restart``, which put stage 2's
    first episodes on held-out evaluation seeds, 1,000,000 and up.)
    """
    return int((seed + 100_003 * stage + 7919 * restart) % (TRAIN_SEED_LIMIT - num_envs))


class Trainer:
    """Owns one run. Use :meth:`create` for a new run, :meth:`resume` to continue one.

    :param cfg: the run's config.
    :param run_dir: the run's directory.
    :param env_factory: ``(env_id, num_envs, seed, history, **env_kwargs) -> VectorEnv``.
    :param model_factory: ``(cfg.model) -> model`` following the drlth.models contract.
    :param teacher_factory: ``(env) -> teacher`` (``act() -> [E, 2]``) for the imitation term
        (``ppo.imitation_coef``); default :func:`drlth.rl.teacher.make_teacher`.
    """

    def __init__(
        self,
        cfg: TrainConfig,
        run_dir: str | Path,
        env_factory: EnvFactory | None = None,
        model_factory: ModelFactory | None = None,
        teacher_factory: Callable[[Any], Any] | None = None,
    ) -> None:
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.env_factory = env_factory or default_env_factory
        self.teacher_factory = teacher_factory or functools.partial(
            default_teacher_factory, config=cfg.teacher
        )
        self.teacher = None  # the imitation term's labeller, while it is on
        if cfg.torch_threads:
            torch.set_num_threads(cfg.torch_threads)
        if cfg.sim_threads:
            set_numba_threads(cfg.sim_threads)
        keep_freed_memory()  # big activations reuse heap memory (no page faults per update)
        self.device = resolve_device(cfg.device)
        with torch.random.fork_rng():
            torch.manual_seed(cfg.seed)
            self.model = (model_factory or default_model_factory)(dict(cfg.model))
        self.model.to(self.device)
        if cfg.precision != "fp32":
            from drlth.models.encoders import bf16_native, set_encoder_precision

            if not set_encoder_precision(self.model, cfg.precision):
                raise ConfigError(
                    f"precision {cfg.precision!r} needs a model with drlth FPV/BEV encoders"
                )
            if self.device.type == "cpu" and not bf16_native():
                warnings.warn(
                    "this CPU has no native bfloat16: precision bf16 will be slow", stacklevel=2
                )
        # fused: one kernel for all parameters (the per-tensor loop cost ~12% of an update)
        self.optimizer = torch.optim.Adam(
            self.model.parameters(), lr=cfg.ppo.learning_rate, eps=1e-5, fused=True
        )
        self.rng = np.random.default_rng(cfg.seed)
        self.torch_gen = torch.Generator().manual_seed(cfg.seed)
        self.curriculum = Curriculum(cfg.curriculum)
        self.normalizer = (
            ReturnNormalizer(cfg.num_envs, cfg.ppo.gamma) if cfg.ppo.normalize_returns else None
        )
        self.global_step = 0
        self.updates = 0
        self.warmup_left = 0  # critic warm-up updates still to run
        self.rescale_critic = False  # divide the critic by the return scale after a rollout
        self.episodes = 0
        self.best_val: dict[int, float] = {}  # stage -> best validation SR so far
        self.env = None
        self.state: RolloutState | None = None
        self.storage: FrameRolloutStorage | None = None
        self.logger: RunLogger | None = None

    # ------------------------------------------------------------ lifecycle
    @classmethod
    def create(cls, cfg: TrainConfig, run_dir: str | Path, **factories) -> Trainer:
        """Start a new run in ``run_dir`` (which must not hold a run yet)."""
        run_dir = Path(run_dir)
        if (run_dir / "checkpoints").exists():
            raise ConfigError(f"{run_dir} already holds a run; use --resume {run_dir}")
        run_dir.mkdir(parents=True, exist_ok=True)
        dump_yaml(cfg, run_dir / "config.yaml")
        tr = cls(cfg, run_dir, **factories)
        if cfg.init_weights:
            tr._load_init_weights(cfg.init_weights)
            tr.warmup_left = cfg.critic_warmup_updates  # a cloned critic: fit it first
            # its values are raw returns; the learner's are scaled: rescale after rollout 1
            tr.rescale_critic = cfg.ppo.normalize_returns
        if cfg.init_log_std is not None:
            tr._set_log_std(cfg.init_log_std)
        # the first stage's seed as before; a run that starts later (curriculum.start_stage)
        # uses that stage's, as a promotion would
        tr._open_stage(reset_seed=_stage_seed(cfg.seed, tr.curriculum.stage, cfg.num_envs))
        tr.logger = RunLogger(run_dir, cfg.log.csv, cfg.log.tensorboard)
        return tr

    @classmethod
    def resume(cls, run_dir: str | Path, cfg: TrainConfig | None = None, **factories) -> Trainer:
        """Continue the run in ``run_dir`` from its newest intact checkpoint.

        :param cfg: optional config; it must equal the run's except for
            ``total_timesteps`` (which may be raised to train longer).
        :raises CheckpointError: when no usable checkpoint exists.
        """
        run_dir = Path(run_dir)
        ckpt = load_checkpoint(find_latest(run_dir / "checkpoints"))
        from drlth.models.checkpoint import legacy_model_mapping

        raw = dict(ckpt.state["config"])
        if isinstance(raw.get("model"), dict):  # a run from before a model field existed
            raw["model"] = legacy_model_mapping(raw["model"], ckpt.model)
        saved = load_dataclass(TrainConfig, raw, "checkpoint config")
        if cfg is not None:
            a, b = to_dict(saved), to_dict(cfg)
            diff = sorted(k for k in a if a[k] != b[k] and k != "total_timesteps")
            if diff:
                raise ConfigError(
                    f"the config differs from run {run_dir} in {', '.join(diff)}; resume with "
                    "the run's own config (only total_timesteps may change)"
                )
            saved = cfg
        tr = cls(saved, run_dir, **factories)
        tr._restore(ckpt)
        tr.logger = RunLogger(run_dir, saved.log.csv, saved.log.tensorboard)
        tr.logger.truncate_after(tr.updates)
        return tr

    def _load_init_weights(self, path: str) -> None:
        from drlth.models.checkpoint import load_model

        src = load_model(path)
        try:
            self.model.load_state_dict(src.state_dict(), strict=True)
        except RuntimeError as exc:
            raise ConfigError(
                f"init_weights {path} does not fit the run's model {dict(self.cfg.model)}: {exc}"
            ) from None

    def _set_log_std(self, value: float | tuple[float, float]) -> None:
        log_std = getattr(self.model, "log_std", None)
        if not isinstance(log_std, torch.nn.Parameter) or log_std.shape != (2,):
            raise ConfigError("init_log_std needs a model with a log_std parameter of shape [2]")
        from drlth.models.network import log_std_tensor

        with torch.no_grad():
            log_std.copy_(log_std_tensor(value).to(log_std))

    def close(self) -> None:
        """Close the env and the logs."""
        if self.env is not None:
            self.env.close()
            self.env = None
        if self.logger is not None:
            self.logger.close()

    @property
    def retained_envs(self) -> int:
        """Envs (the first ones) running the first stage's scenario in a later stage."""
        c = self.cfg
        if self.curriculum.stage == 0:
            return 0
        return int(round(c.curriculum.stage2_task1_fraction * c.num_envs))

    def _make_env(self, seed: int):
        c = self.cfg
        kw = dict(c.env_kwargs)
        n1 = self.retained_envs
        if n1 == 0:
            return self.env_factory(self.curriculum.env_id, c.num_envs, seed, history=1, **kw)
        first = self.env_factory(c.curriculum.stages[0], n1, seed, history=1, **kw)
        rest = self.env_factory(self.curriculum.env_id, c.num_envs - n1, seed + n1, history=1, **kw)
        return MixedVecEnv([first, rest])

    def validate(self) -> ValidationResult:
        """Deterministic episodes of the current stage on validation seeds (no training RNG)."""
        c, cur = self.cfg, self.curriculum.cfg
        seeds = tuning_seeds(cur.validation_episodes, cur.validation_seed_offset)
        env_id = self.curriculum.env_id

        def make_env(n: int, seed: int):
            return self.env_factory(env_id, n, seed, history=1, **dict(c.env_kwargs))

        return validate(make_env, self.model, seeds, c.num_envs, c.history, c.collect_threads)

    def _rescale_critic(self, last_value: np.ndarray) -> np.ndarray:
        """Put a cloned critic (fitted to raw discounted returns, :mod:`drlth.rl.bc`) into the
        normalised units: divide its last (affine) layer, and the rollout's values, by the
        return scale measured on the first rollout."""
        scale = self.normalizer.scale
        with torch.no_grad():
            for p in value_parameters(self.model):
                p.div_(scale)
        self.storage.values /= scale
        self.rescale_critic = False
        return last_value / scale

    def imitation_coef(self) -> float:
        """Weight of the imitation term for the next update: ``imitation_coef *
        imitation_decay ** updates``, held at ``imitation_min`` when that is set, else 0 once
        below 1 % of its start (or when off)."""
        p = self.cfg.ppo
        coef = p.imitation_coef * p.imitation_decay**self.updates
        if p.imitation_min > 0:
            return max(coef, p.imitation_min)
        return coef if coef >= 0.01 * p.imitation_coef and coef > 0 else 0.0

    def _set_env(self, env) -> None:
        self.env = env
        self.teacher = self.teacher_factory(env) if self.imitation_coef() > 0 else None

    def _open_stage(self, reset_seed: int) -> None:
        if self.env is not None:
            self.env.close()
        self._set_env(self._make_env(reset_seed))
        obs, _info = self.env.reset(seed=reset_seed)
        self.state = RolloutState.start(obs, self.cfg.history)
        if self.normalizer is not None:  # new episodes: their returns restart
            self.normalizer.ret[:] = 0.0
        fpv_shape = obs["fpv"].shape[2:]
        bev_shape = obs["bev"].shape[2:]
        self.storage = FrameRolloutStorage(
            self.cfg.num_envs, self.cfg.ppo.n_steps, self.cfg.history, fpv_shape, bev_shape
        )

    # ------------------------------------------------------------ one update
    def train_update(self) -> dict[str, Any]:
        """Collect one rollout, compute advantages, update, advance the curriculum.

        :returns: the logged row.
        """
        c = self.cfg
        t0 = time.perf_counter()
        imitation = self.imitation_coef()
        last_value, episodes = collect(
            self.env,
            self.model,
            self.storage,
            self.state,
            c.ppo.gamma,
            self.torch_gen,
            threads=c.collect_threads,
            normalizer=self.normalizer,
            teacher=self.teacher if imitation > 0 else None,
        )
        if self.rescale_critic:
            last_value = self._rescale_critic(last_value)
        advantages(self.storage, last_value, c.ppo)
        warmup = self.warmup_left > 0  # critic warm-up: the value head alone
        low, high = action_bounds(self.env)
        stats = update(
            self.model,
            self.optimizer,
            self.storage,
            c.ppo,
            self.rng,
            value_only=warmup,
            imitation_coef=0.0 if warmup else imitation,
            half_range=(high - low) / 2,
        )
        self.warmup_left = max(0, self.warmup_left - 1)
        # the next rollout starts from windows of the updated encoder, not the stale ones
        refresh_history(self.model, self.storage, self.state, threads=c.collect_threads)
        self.storage.roll_prefix()
        steps = c.num_envs * c.ppo.n_steps
        elapsed = time.perf_counter() - t0
        self.global_step += steps
        self.updates += 1
        self.episodes += len(episodes)
        stage, env_id = self.curriculum.stage, self.curriculum.env_id
        n1 = self.retained_envs
        own = [e for e in episodes if e.env >= n1]  # this stage's envs, not the retained ones
        self.curriculum.record([e.success for e in own], steps)
        val_sr = float("nan")
        if self.curriculum.needs_validation():
            val_sr = self.validate().success_rate
            self.curriculum.record_validation(val_sr)
            self._keep_best(val_sr, stage, env_id)
        row = self._row(own, stats, steps / elapsed, stage, env_id)
        retained = [e for e in episodes if e.env < n1]
        row["sr_task1"] = (
            float(np.mean([e.success for e in retained])) if retained else float("nan")
        )
        row["val_sr"] = val_sr
        row["critic_warmup"] = float(warmup)
        row["imitation_coef"] = 0.0 if warmup else imitation
        if self.teacher is not None and self.imitation_coef() == 0.0:
            self.teacher = None  # decayed away: no more labels
        if self.curriculum.should_promote():
            self.curriculum.promote()
            self._open_stage(reset_seed=_stage_seed(c.seed, self.curriculum.stage, c.num_envs))
            self.warmup_left = c.critic_warmup_updates
        if self.logger is not None:
            self.logger.log(row)
        return row

    def _row(self, episodes: list[Episode], stats, sps: float, stage: int, env_id: str) -> dict:
        nan = float("nan")
        row: dict[str, Any] = {
            "update": self.updates,
            "global_step": self.global_step,
            "stage": stage,
            "env_id": env_id,
            "episodes": len(episodes),
            "return_mean": float(np.mean([e.ret for e in episodes])) if episodes else nan,
            "length_mean": float(np.mean([e.length for e in episodes])) if episodes else nan,
            "sr": float(np.mean([e.success for e in episodes])) if episodes else nan,
            "rolling_sr": self.curriculum.rolling_sr(),
            "steps_per_s": sps,
            "return_scale": self.normalizer.scale if self.normalizer is not None else 1.0,
        }
        for k in REWARD_TERMS:
            vals = [e.terms[k] for e in episodes if k in e.terms]
            row[f"{k}_mean"] = float(np.mean(vals)) if vals else nan
        row.update(stats)
        return row

    def train(
        self,
        max_updates: int | None = None,
        max_seconds: float | None = None,
        callback: Callable[[dict[str, Any]], bool] | None = None,
        desc: str | None = None,
    ) -> None:
        """Train until ``total_timesteps`` (or ``max_updates`` more updates, or until the
        first update that ends after ``max_seconds`` of wall time in this call; at least one).

        Checkpoints every ``checkpoint_every`` updates and at the end. A
        non-finite observation, reward, loss or gradient raises before anything
        is written.

        :param callback: called with each update's row (after it is logged, before that
            update's checkpoint); returning True ends training after this update.
        :param desc: the progress bar's description (e.g. the recipe's phase).
        """
        c = self.cfg
        bar = None
        if c.log.progress_bar:
            from tqdm import tqdm

            bar = tqdm(
                total=c.total_timesteps,
                initial=self.global_step,
                unit="step",
                dynamic_ncols=True,
                desc=desc,
            )
        done = 0
        t_start = time.perf_counter()
        try:
            while (
                self.global_step < c.total_timesteps
                and (max_updates is None or done < max_updates)
                and (
                    max_seconds is None or done == 0 or time.perf_counter() - t_start < max_seconds
                )
            ):
                row = self.train_update()
                done += 1
                if bar is not None:
                    bar.update(c.num_envs * c.ppo.n_steps)
                    bar.set_postfix(
                        stage=row["stage"],
                        ret=f"{row['return_mean']:.2f}",
                        sr=f"{row['rolling_sr']:.2f}",
                        sps=f"{row['steps_per_s']:.0f}",
                    )
                stop = callback is not None and bool(callback(row))
                if self.updates % c.checkpoint_every == 0:
                    self.save()
                if stop:
                    break
            if self.updates % c.checkpoint_every != 0:
                self.save()
        finally:
            if bar is not None:
                bar.close()

    def _keep_best(self, val_sr: float, stage: int, env_id: str) -> None:
        """Write the model to ``RUN/best_stage<k>/`` (k = stage + 1) when ``val_sr`` is at least
        the stage's best so far (ties: the later), with a ``selection.json``; a
        ``drlth eval --checkpoint`` directory, critic in raw-return units."""
        if not np.isfinite(val_sr) or val_sr < self.best_val.get(stage, -1.0):
            return
        if not hasattr(self.model, "cfg"):  # not a drlth model: nothing to write it from
            return
        import copy
        import json
        import shutil

        from drlth.models.checkpoint import save_model

        self.best_val[stage] = float(val_sr)
        m = copy.deepcopy(self.model).cpu()
        scale = self.normalizer.scale if self.normalizer is not None else 1.0
        if scale != 1.0:
            with torch.no_grad():
                for p in value_parameters(m):
                    p.mul_(scale)
        dst = self.run_dir / f"best_stage{stage + 1}"
        tmp = dst.with_name(f".{dst.name}.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        save_model(m, tmp)
        cur = self.curriculum.cfg
        doc = {
            "val_sr": float(val_sr),
            "stage": stage + 1,
            "env_id": env_id,
            "update": self.updates,
            "global_step": self.global_step,
            "episodes": cur.validation_episodes,
            "first_seed": int(tuning_seeds(1, cur.validation_seed_offset)[0]),
        }
        (tmp / "selection.json").write_text(json.dumps(doc, indent=2) + "\n")
        if dst.exists():
            shutil.rmtree(dst)
        tmp.rename(dst)

    # ------------------------------------------------------------ checkpoints
    def save(self) -> Path:
        """Write a checkpoint of the current state (between rollouts)."""
        st = self.state
        arrays: dict[str, np.ndarray] = {
            f"obs/{k}": np.ascontiguousarray(v) for k, v in st.obs.items()
        }
        arrays["age"] = st.age
        arrays["ep_return"] = st.ep_return
        arrays["ep_length"] = st.ep_length
        for k, v in st.ep_terms.items():
            arrays[f"ep_terms/{k}"] = v
        for name, h in (("fr_hist", st.fr_hist), ("fl_hist", st.fl_hist)):
            if h.window is not None:
                arrays[name] = h.window.detach().cpu().numpy()
        P = self.storage.prefix
        arrays["prefix_fpv"] = self.storage.fpv[:, :P]
        arrays["prefix_bev"] = self.storage.bev[:, :P]
        arrays["torch_rng"] = self.torch_gen.get_state().numpy()
        return_norm = None
        if self.normalizer is not None:
            return_norm, arrays["return_norm_ret"] = self.normalizer.state_dict()
        env_state = None
        if hasattr(self.env, "get_state"):
            env_state = split_arrays(self.env.get_state(), arrays, "env")
        state = {
            "drlth_version": drlth.__version__,
            "torch_version": torch.__version__,
            "numpy_version": np.__version__,
            "config": to_dict(self.cfg),
            "global_step": self.global_step,
            "updates": self.updates,
            "episodes": self.episodes,
            "curriculum": self.curriculum.state_dict(),
            "numpy_rng": self.rng.bit_generator.state,
            "env_state": env_state,
            "return_norm": return_norm,
            "warmup_left": self.warmup_left,
            "best_val": {str(k): v for k, v in self.best_val.items()},
            "rescale_critic": self.rescale_critic,
            "hist_dtype": str(st.fr_hist.window.dtype) if st.fr_hist.window is not None else None,
        }
        return save_checkpoint(
            self.run_dir / "checkpoints",
            f"update_{self.updates:08d}",
            self.model.state_dict(),
            self.optimizer.state_dict(),
            arrays,
            state,
            keep=self.cfg.keep_checkpoints,
        )

    def _restore(self, ckpt) -> None:
        s, a = ckpt.state, ckpt.arrays
        try:
            self.model.load_state_dict(ckpt.model)
            self.optimizer.load_state_dict(optimizer_from_flat(ckpt.optimizer, s["optimizer"]))
            self.rng.bit_generator.state = s["numpy_rng"]
            self.torch_gen.set_state(torch.from_numpy(a["torch_rng"].copy()))
            self.curriculum.load_state_dict(s["curriculum"])
            self.global_step = int(s["global_step"])
            self.updates = int(s["updates"])
            self.episodes = int(s["episodes"])
            self.warmup_left = int(s.get("warmup_left", 0))
            self.best_val = {int(k): float(v) for k, v in (s.get("best_val") or {}).items()}
            self.rescale_critic = bool(s.get("rescale_critic", False))
            if self.normalizer is not None and s.get("return_norm") is not None:
                self.normalizer.load_state_dict(s["return_norm"], a["return_norm_ret"])
        except (KeyError, RuntimeError, ValueError, TypeError) as exc:
            raise CheckpointError(f"checkpoint {ckpt.path} does not fit this run: {exc}") from None
        stage = self.curriculum.stage
        if s.get("env_state") is not None:
            self._set_env(self._make_env(_stage_seed(self.cfg.seed, stage, self.cfg.num_envs)))
            self.env.reset(seed=_stage_seed(self.cfg.seed, stage, self.cfg.num_envs))
            if not hasattr(self.env, "set_state"):
                raise CheckpointError(
                    "the checkpoint holds an env state but the env cannot load it"
                )
            self.env.set_state(join_arrays(s["env_state"], a))
            obs = {k[4:]: a[k].copy() for k in a if k.startswith("obs/")}
            st = RolloutState.start(obs, self.cfg.history)
            st.age = a["age"].copy()
            st.ep_return = a["ep_return"].copy()
            st.ep_length = a["ep_length"].copy()
            st.ep_terms = {k[9:]: a[k].copy() for k in a if k.startswith("ep_terms/")}
            for name, h in (("fr_hist", st.fr_hist), ("fl_hist", st.fl_hist)):
                if name in a:
                    h.window = torch.from_numpy(a[name].copy()).to(self.device)
            self.state = st
            self.storage = FrameRolloutStorage(
                self.cfg.num_envs,
                self.cfg.ppo.n_steps,
                self.cfg.history,
                obs["fpv"].shape[2:],
                obs["bev"].shape[2:],
            )
            self.storage.set_prefix(a["prefix_fpv"], a["prefix_bev"])
        else:
            warnings.warn(
                "the env has no get_state/set_state: the resumed run starts new episodes "
                "(the learner state is restored exactly)",
                stacklevel=2,
            )
            self._open_stage(
                reset_seed=_stage_seed(
                    self.cfg.seed, stage, self.cfg.num_envs, restart=self.updates
                )
            )
