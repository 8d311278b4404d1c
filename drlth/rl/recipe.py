"""The one-command training recipe: ``drlth train CONFIG`` with a ``recipe:`` section.

Phases, in order (:data:`~drlth.rl.recipe_config.PHASES`; each one's settings and budget in
:mod:`drlth.rl.recipe_config`):

1. ``demos``: the privileged teacher drives the first curriculum stage with DART noise;
2. ``bc``: behaviour cloning on those demonstrations (:func:`drlth.rl.bc.fit_bc`);
3. ``dagger``: DAgger rounds (the model drives, the teacher labels, refit on all data);
4. ``ppo_stage1``: PPO on the first stage, until the curriculum's promotion rule or budget;
5. ``ppo_stage2``: PPO on the second stage (with the Task-1 share and, if configured, the
   decaying imitation term).

Run directory::

    RUN/config.yaml            the resolved TrainConfig (recipe included)
    RUN/recipe.json            manifest: phases, completed ones, outputs, validations, best
    RUN/recipe.csv, RUN/tb/    BC / DAgger epochs, validations, phase ends (``phase`` column)
    RUN/demos/demos.npz        teacher demonstrations (npz, no pickle)
    RUN/bc/model/              BC model (config.json + model.safetensors)
    RUN/dagger/round_K/        data.npz, model/
    RUN/ppo_stage1/, RUN/ppo_stage2/   PPO runs (config.yaml, progress.csv, tb/, checkpoints/)
                               and model/, the phase's last model
    RUN/best/, RUN/final/      selected models (+ selection.json)
    RUN/recipe_summary.json    phases, best and final with their validation SR

Resume (``drlth train CONFIG --resume RUN``) skips the completed phases of the manifest,
continues a DAgger phase after its last finished round and a PPO phase from its newest
checkpoint (exactly, :meth:`drlth.rl.trainer.Trainer.resume`); demonstrations and BC
restart. Every model the recipe writes has its critic in raw-return units (a PPO critic is
multiplied back by the return scale), so the next phase treats it as a cloned critic.

Selection: the deterministic policy plays validation episodes (seeds 990,000 and up, never
evaluation seeds) after BC, after each DAgger round, every ``selection.every_updates`` PPO
updates and at each PPO phase's end; ``best/`` is the model of the highest SR (ties: the
later), ``final/`` the last model.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import os
import shutil
import time
import uuid
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch

from drlth.config import dump_yaml, load_dataclass, read_yaml, to_dict
from drlth.errors import CheckpointError, ConfigError
from drlth.rl.alloc import keep_freed_memory
from drlth.rl.bc import BatchedStudent, collect_demos, fit_bc, load_demos, save_demos
from drlth.rl.config import TrainConfig, phase_train_config
from drlth.rl.logger import RECIPE_COLUMNS, RunLogger
from drlth.rl.mixed import MixedVecEnv
from drlth.rl.ppo import value_parameters
from drlth.rl.trainer import (
    TRAIN_SEED_LIMIT,
    Trainer,
    default_env_factory,
    default_model_factory,
    default_teacher_factory,
    resolve_device,
)
from drlth.rl.validation import validate

__all__ = ["MANIFEST", "SUMMARY", "Recipe", "is_recipe_run"]

MANIFEST = "recipe.json"
SUMMARY = "recipe_summary.json"
FORMAT = "drlth-recipe"
FORMAT_VERSION = 1

#: Module-level function of each phase (looked up when called, so tests can wrap them).
PHASE_FUNCTIONS = {
    "demos": "phase_demos",
    "bc": "phase_bc",
    "dagger": "phase_dagger",
    "ppo_stage1": "phase_ppo",
    "ppo_stage2": "phase_ppo",
}


def is_recipe_run(run_dir: str | Path) -> bool:
    """Whether ``run_dir`` holds a recipe run (its manifest)."""
    return (Path(run_dir) / MANIFEST).is_file()


def _finite(obj: Any) -> Any:
    """``obj`` with NaN/Inf floats as None (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.generic):
        return _finite(obj.item())
    return obj


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON to ``path`` through an fsync'ed temporary sibling and ``os.replace``."""
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    with open(tmp, "w") as f:
        json.dump(_finite(obj), f, indent=1, allow_nan=False)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _replace_dir(src: Path, dst: Path) -> None:
    """Move directory ``src`` to ``dst``, replacing an existing ``dst`` (two renames)."""
    if dst.exists():
        old = dst.with_name(f".{dst.name}.old-{uuid.uuid4().hex[:8]}")
        os.rename(dst, old)
        os.rename(src, dst)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.rename(src, dst)


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass


class Recipe:
    """One recipe run. Use :meth:`create` for a new run, :meth:`resume` to continue one,
    then :meth:`run`.

    :param cfg: the run's config (``cfg.recipe`` set).
    :param run_dir: the run's directory.
    :param max_minutes: wall-time budget of the recipe (replaces ``recipe.max_minutes``).
    :param max_updates: at most this many PPO updates per PPO phase and session (for tests).
    :param env_factory, model_factory, teacher_factory: as :class:`~drlth.rl.trainer.Trainer`'s.
    """

    def __init__(
        self,
        cfg: TrainConfig,
        run_dir: str | Path,
        manifest: dict[str, Any],
        max_minutes: float | None = None,
        max_updates: int | None = None,
        env_factory=None,
        model_factory=None,
        teacher_factory=None,
    ) -> None:
        if cfg.recipe is None:
            raise ConfigError("the config has no recipe section")
        self.cfg = cfg
        self.rcfg = cfg.recipe
        self.run_dir = Path(run_dir)
        self.manifest = manifest
        self.max_minutes = max_minutes if max_minutes is not None else cfg.recipe.max_minutes
        self.max_updates = max_updates
        self.factories = {
            "env_factory": env_factory or default_env_factory,
            "model_factory": model_factory or default_model_factory,
            "teacher_factory": teacher_factory
            or functools.partial(default_teacher_factory, config=cfg.teacher),
        }
        if cfg.torch_threads:
            torch.set_num_threads(cfg.torch_threads)
        if cfg.sim_threads:
            from drlth.sim import set_numba_threads

            set_numba_threads(cfg.sim_threads)
        keep_freed_memory()
        self.device = resolve_device(cfg.device)
        self._demos = None  # the demonstrations, once collected or loaded
        # the recipe clock: seconds of the completed phases, then this session's
        self.clock0 = time.perf_counter() - float(manifest.get("clock_s", 0.0))
        self.log = RunLogger(
            self.run_dir,
            cfg.log.csv,
            cfg.log.tensorboard,
            filename="recipe.csv",
            columns=RECIPE_COLUMNS,
            tag=None,
            step_key="wall_s",
        )

    # ------------------------------------------------------------ lifecycle
    @classmethod
    def create(cls, cfg: TrainConfig, run_dir: str | Path, **kw) -> Recipe:
        """Start a new recipe run in ``run_dir`` (which must not hold a run yet)."""
        run_dir = Path(run_dir)
        if is_recipe_run(run_dir) or (run_dir / "checkpoints").exists():
            raise ConfigError(f"{run_dir} already holds a run; use --resume {run_dir}")
        if cfg.recipe is None:
            raise ConfigError("the config has no recipe section")
        run_dir.mkdir(parents=True, exist_ok=True)
        dump_yaml(cfg, run_dir / "config.yaml")
        manifest = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "phases": list(cfg.recipe.enabled_phases()),
            "completed": [],
            "current": None,
            "records": {},
            "dagger_rounds": [],
            "validations": [],
            "best": None,
            "clock_s": 0.0,
            "sessions": 1,
        }
        write_json_atomic(run_dir / MANIFEST, manifest)
        return cls(cfg, run_dir, manifest, **kw)

    @classmethod
    def resume(cls, run_dir: str | Path, cfg: TrainConfig | None = None, **kw) -> Recipe:
        """Continue the recipe run in ``run_dir``.

        :param cfg: optional config; it must equal the run's except for
            ``recipe.max_minutes``.
        :raises CheckpointError: no readable manifest.
        :raises ConfigError: a config that differs from the run's.
        """
        run_dir = Path(run_dir)
        try:
            manifest = json.loads((run_dir / MANIFEST).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise CheckpointError(f"{run_dir} has no readable {MANIFEST}: {exc}") from None
        if manifest.get("format") != FORMAT or manifest.get("format_version") != FORMAT_VERSION:
            raise CheckpointError(f"{run_dir / MANIFEST} is not a {FORMAT} v{FORMAT_VERSION} file")
        saved = load_dataclass(TrainConfig, read_yaml(run_dir / "config.yaml"), "run config")
        if cfg is not None:
            a, b = to_dict(saved), to_dict(cfg)
            for d in (a, b):
                if d.get("recipe"):
                    d["recipe"] = dict(d["recipe"], max_minutes=None)
            diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            if diff:
                raise ConfigError(
                    f"the config differs from run {run_dir} in {', '.join(diff)}; resume with "
                    "the run's own config (only recipe.max_minutes may change)"
                )
            saved = cfg
        manifest["sessions"] = int(manifest.get("sessions", 1)) + 1
        write_json_atomic(run_dir / MANIFEST, manifest)
        return cls(saved, run_dir, manifest, **kw)

    def close(self) -> None:
        """Close the recipe's logs."""
        self.log.close()

    # ------------------------------------------------------------ helpers
    def path(self, rel: str) -> Path:
        """``RUN/rel``."""
        return self.run_dir / rel

    def save_manifest(self) -> None:
        """Write the manifest atomically."""
        write_json_atomic(self.run_dir / MANIFEST, self.manifest)

    def now(self) -> float:
        """Seconds on the recipe clock (completed phases of earlier sessions included)."""
        return time.perf_counter() - self.clock0

    def deadline(self, name: str) -> float | None:
        """``time.perf_counter()`` by which phase ``name`` should end (None: no time budget):
        the recipe's start plus the shares of the phases up to ``name`` (module docstring of
        :mod:`drlth.rl.recipe_config`)."""
        if self.max_minutes is None:
            return None
        phases = self.rcfg.enabled_phases()
        done = sum(self.rcfg.phase(p).time_share for p in phases[: phases.index(name) + 1])
        return self.clock0 + 60.0 * self.max_minutes * done / self.rcfg.total_share()

    def make_env(self, env_id: str, num_envs: int, seed: int):
        """A VectorEnv (history 1) of ``env_id`` with the run's ``env_kwargs``."""
        return self.factories["env_factory"](
            env_id, num_envs, seed, history=1, **dict(self.cfg.env_kwargs)
        )

    def make_phase_env(self, env_ids: tuple[str, ...] | None, num_envs: int, seed: int):
        """The env of a demonstration or DAgger phase: ``env_ids`` (null: the first curriculum
        stage) with the ``num_envs`` envs split evenly, earlier ids taking the remainder;
        env ``j`` of the whole is seeded ``seed + j`` (:class:`MixedVecEnv`)."""
        ids = tuple(env_ids) if env_ids else (self.cfg.curriculum.stages[0],)
        if len(ids) == 1:
            return self.make_env(ids[0], num_envs, seed)
        if num_envs < len(ids):
            raise ConfigError(
                f"num_envs {num_envs} is fewer than the {len(ids)} env ids of a recipe phase"
            )
        sizes = [num_envs // len(ids) + (i < num_envs % len(ids)) for i in range(len(ids))]
        offsets = np.cumsum([0, *sizes[:-1]])
        parts = [self.make_env(i, n, seed + int(o)) for i, n, o in zip(ids, sizes, offsets)]
        return MixedVecEnv(parts)

    def seed(self, offset: int) -> int:
        """A training reset seed (``cfg.seed + offset``), below the validation range."""
        return int((self.cfg.seed + offset) % (TRAIN_SEED_LIMIT - self.cfg.num_envs))

    def new_model(self) -> torch.nn.Module:
        """The run's network, initialised from ``cfg.seed`` (as the trainer does)."""
        with torch.random.fork_rng():
            torch.manual_seed(self.cfg.seed)
            model = self.factories["model_factory"](dict(self.cfg.model))
        log_std = getattr(model, "log_std", None)
        if isinstance(log_std, torch.nn.Parameter):
            with torch.no_grad():
                log_std.fill_(self.rcfg.bc.log_std)
        return model.to(self.device)

    @contextmanager
    def bar(self, desc: str, total: int, unit: str):
        """A tqdm progress bar named after the phase (a no-op without ``log.progress_bar``)."""
        if not self.cfg.log.progress_bar:
            yield _NoBar()
            return
        from tqdm import tqdm

        with tqdm(total=total, desc=desc, unit=unit, dynamic_ncols=True) as b:
            yield b

    def event(self, phase: str, event: str, **values) -> None:
        """One row of recipe.csv / TensorBoard."""
        self.log.log({"phase": phase, "event": event, "wall_s": self.now(), **values})

    def demos(self):
        """The teacher's demonstrations (collected this session or read from RUN/demos)."""
        if self._demos is None:
            self._demos, _ = load_demos(self.path(self.manifest["records"]["demos"]["demos"]))
        return self._demos

    def model_of(self, name: str) -> str | None:
        """RUN-relative model directory that phase ``name`` produced (None: none)."""
        rec = self.manifest["records"].get(name)
        return None if rec is None else rec.get("model")

    def previous_model(self, name: str) -> str | None:
        """The model directory of the last completed phase before ``name`` that made one."""
        phases = self.rcfg.enabled_phases()
        for p in reversed(phases[: phases.index(name)]):
            if self.model_of(p) is not None:
                return self.model_of(p)
        return None

    def save_model(self, model: torch.nn.Module, rel: str, value_scale: float = 1.0) -> str:
        """Write ``model`` (critic multiplied by ``value_scale``) to ``RUN/rel`` atomically."""
        from drlth.models.checkpoint import save_model

        m = copy.deepcopy(model).cpu()
        if value_scale != 1.0:
            with torch.no_grad():
                for p in value_parameters(m):
                    p.mul_(value_scale)
        dst = self.path(rel)
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_name(f".{dst.name}.tmp-{uuid.uuid4().hex[:8]}")
        save_model(m, tmp)
        _replace_dir(tmp, dst)
        return rel

    # ------------------------------------------------------------ selection
    def validation_seeds(self) -> list[int]:
        """Seeds of the selection's validation episodes (990,000 + offset + i)."""
        from drlth.seeds import tuning_seeds

        s = self.rcfg.selection
        return tuning_seeds(s.episodes, s.seed_offset)

    def selection_env_ids(self) -> tuple[str, ...]:
        """Env ids of the selection (default: the first curriculum stage)."""
        return self.rcfg.selection.env_ids or (self.cfg.curriculum.stages[0],)

    def validate_model(self, model: torch.nn.Module) -> dict[str, float]:
        """Deterministic validation SR of ``model`` per selection env id."""
        c = self.cfg
        out = {}
        for env_id in self.selection_env_ids():

            def make_env(n: int, seed: int, env_id=env_id):
                return self.make_env(env_id, n, seed)

            res = validate(
                make_env, model, self.validation_seeds(), c.num_envs, c.history, c.collect_threads
            )
            out[env_id] = res.success_rate
        return out

    def select(
        self,
        phase: str,
        model: torch.nn.Module,
        *,
        round: int | None = None,
        update: int | None = None,
        global_step: int | None = None,
        value_scale: float = 1.0,
        per_env: dict[str, float] | None = None,
    ) -> dict[str, Any]:
        """Validate ``model`` (or take ``per_env``, a validation already run), record it, and
        make it ``best/`` when its SR is at least the best so far (ties: the later)."""
        t0 = time.perf_counter()
        per_env = per_env if per_env is not None else self.validate_model(model)
        entry = {
            "phase": phase,
            "round": round,
            "update": update,
            "global_step": global_step,
            "sr": float(np.mean(list(per_env.values()))),
            "per_env": per_env,
            "episodes": self.rcfg.selection.episodes,
            "wall_s": self.now(),
        }
        key = (phase, round, update)
        vals = [
            v for v in self.manifest["validations"] if (v["phase"], v["round"], v["update"]) != key
        ]
        vals.append(entry)
        self.manifest["validations"] = vals
        best = self.manifest["best"]
        if best is None or entry["sr"] >= best["sr"]:
            self.save_model(model, "best", value_scale)
            self.manifest["best"] = dict(entry, path="best")
            write_json_atomic(self.path("best") / "selection.json", self.manifest["best"])
        self.save_manifest()
        self.event(
            phase,
            "validation",
            round=round,
            update=update,
            global_step=global_step,
            episodes=entry["episodes"],
            val_sr=entry["sr"],
            seconds=time.perf_counter() - t0,
        )
        return entry

    def validated(self, phase: str, round: int | None, update: int | None) -> bool:
        """Whether a validation of that model is recorded."""
        return any(
            (v["phase"], v["round"], v["update"]) == (phase, round, update)
            for v in self.manifest["validations"]
        )

    # ------------------------------------------------------------ running
    def run(self) -> dict[str, Any]:
        """Run the phases not completed yet, then write ``final/`` and the summary.

        :returns: the summary (also in ``RUN/recipe_summary.json``).
        """
        g = globals()
        for name in self.manifest["phases"]:
            if name in self.manifest["completed"]:
                continue
            self.manifest["current"] = name
            self.save_manifest()
            t0 = time.perf_counter()
            record = g[PHASE_FUNCTIONS[name]](self, name)
            record["seconds"] = time.perf_counter() - t0
            self.manifest["records"][name] = record
            self.manifest["completed"].append(name)
            self.manifest["clock_s"] = self.now()
            self.manifest["current"] = None
            self.save_manifest()
            self.event(name, "phase_end", seconds=record["seconds"])
        return self.finish()

    def finish(self) -> dict[str, Any]:
        """Copy the last model to ``final/`` and write ``recipe_summary.json``."""
        last = next(p for p in reversed(self.manifest["phases"]) if self.model_of(p) is not None)
        rel = self.model_of(last)
        tmp = self.path(f".final.tmp-{uuid.uuid4().hex[:8]}")
        shutil.copytree(self.path(rel), tmp)
        final_val = next(
            (v for v in reversed(self.manifest["validations"]) if v["phase"] == last), None
        )
        final = {**(final_val or {}), "phase": last, "path": "final", "source": rel}
        write_json_atomic(tmp / "selection.json", final)
        _replace_dir(tmp, self.path("final"))
        seeds = self.validation_seeds()
        summary = {
            "run": str(self.run_dir),
            "phases": [
                {"name": p, **self.manifest["records"][p]} for p in self.manifest["completed"]
            ],
            "best": self.manifest["best"],
            "final": final,
            "validations": self.manifest["validations"],
            "selection": {
                "env_ids": list(self.selection_env_ids()),
                "episodes": self.rcfg.selection.episodes,
                "seeds": [seeds[0], seeds[-1]],
            },
            "wall_s": self.manifest["clock_s"],
            "sessions": self.manifest["sessions"],
        }
        write_json_atomic(self.path(SUMMARY), summary)
        return summary


# ---------------------------------------------------------------- the phases
def phase_demos(rc: Recipe, name: str = "demos") -> dict[str, Any]:
    """Phase 1: teacher demonstrations with DART noise on the first curriculum stage."""
    c, ph = rc.cfg, rc.rcfg.demos
    seed = rc.seed(0)
    env = rc.make_phase_env(ph.env_ids, c.num_envs, seed)
    try:
        teacher = rc.factories["teacher_factory"](env)
        with rc.bar(name, ph.steps * c.num_envs, "step") as bar:
            st, summary = collect_demos(
                env,
                None,
                ph.steps,
                noise_std=tuple(ph.noise_std),
                seed=seed,
                gamma=c.ppo.gamma,
                teacher=teacher,
                history=c.history,
                progress=bar.update,
            )
    finally:
        env.close()
    save_demos(st, rc.path("demos/demos.npz"), summary)
    rc._demos = st
    rc.event(name, "data", **{k: summary[k] for k in ("samples", "episodes", "success_rate")})
    return {"demos": "demos/demos.npz", "summary": summary}


def _fit(rc: Recipe, name: str, model, data, epochs, lr, seed, deadline, round=None, mirror=0.0):
    c = rc.cfg
    L, per_mb = c.ppo.chunk_len, c.ppo.minibatch_size // c.ppo.chunk_len
    n_mb = sum(-(-x.num_envs * -(-x.n_steps // L) // per_mb) for x in data)  # ceil divisions
    hist: list[dict] = []

    def log(line: str) -> None:
        row = json.loads(line)
        hist.append(row)
        rc.event(name, "epoch", round=round, **row)

    with rc.bar(name if round is None else f"{name} {round} fit", epochs * n_mb, "mb") as bar:
        fit_bc(
            model,
            data,
            epochs=epochs,
            lr=lr,
            chunk_len=c.ppo.chunk_len,
            minibatch_size=c.ppo.minibatch_size,
            seed=seed,
            log=log,
            progress=bar.update,
            deadline=deadline,
            mirror=mirror,
        )
    return hist


def phase_bc(rc: Recipe, name: str = "bc") -> dict[str, Any]:
    """Phase 2: behaviour cloning from a seeded init on the demonstrations."""
    ph = rc.rcfg.bc
    model = rc.new_model()
    hist = _fit(
        rc,
        name,
        model,
        [rc.demos()],
        ph.epochs,
        ph.learning_rate,
        rc.cfg.seed,
        rc.deadline(name),
        mirror=ph.mirror,
    )
    rel = rc.save_model(model, "bc/model")
    val = rc.select(name, model)
    return {"model": rel, "summary": {"epochs": len(hist), "val_sr": val["sr"]}}


def phase_dagger(rc: Recipe, name: str = "dagger") -> dict[str, Any]:
    """Phase 3: DAgger rounds after the last finished one (a round is resumable as a unit)."""
    from drlth.models.checkpoint import load_model

    c, ph = rc.cfg, rc.rcfg.dagger
    done = rc.manifest["dagger_rounds"]
    data = [rc.demos()] + [load_demos(rc.path(r["data"]))[0] for r in done]
    start = done[-1]["model"] if done else rc.previous_model(name)
    model = load_model(rc.path(start)).to(rc.device)
    deadline = rc.deadline(name)
    env = rc.make_phase_env(ph.env_ids, c.num_envs, rc.seed(10_000))
    try:
        teacher = rc.factories["teacher_factory"](env)
        for r in range(len(done) + 1, ph.rounds + 1):
            if done and deadline is not None and time.perf_counter() >= deadline:
                break
            steps = ph.round_steps(r)
            student = BatchedStudent(
                copy.deepcopy(model).eval(), c.num_envs, c.history, c.collect_threads
            )
            with rc.bar(f"{name} {r}/{ph.rounds} collect", steps * c.num_envs, "step") as bar:
                st, summary = collect_demos(
                    env,
                    None,
                    steps,
                    noise_std=tuple(ph.noise_std),
                    seed=rc.seed(10_000 * r),
                    gamma=c.ppo.gamma,
                    teacher=teacher,
                    student=student,
                    history=c.history,
                    progress=bar.update,
                )
            rc.event(
                name,
                "data",
                round=r,
                **{k: summary[k] for k in ("samples", "episodes", "success_rate")},
            )
            data.append(st)
            _fit(
                rc,
                name,
                model,
                data,
                ph.epochs,
                ph.learning_rate,
                c.seed + r,
                deadline,
                r,
                mirror=ph.mirror,
            )
            base = f"dagger/round_{r}"
            save_demos(st, rc.path(f"{base}/data.npz"), summary)
            rel = rc.save_model(model, f"{base}/model")
            rc.select(name, model, round=r)
            done.append({"round": r, "data": f"{base}/data.npz", "model": rel, **summary})
            rc.save_manifest()
    finally:
        env.close()
    model_out = done[-1]["model"] if done else start
    if done and ph.hand_on == "best":
        sr = {
            v["round"]: v["sr"]
            for v in rc.manifest["validations"]
            if v["phase"] == name and v["round"] is not None
        }
        best = max(done, key=lambda r: (sr.get(r["round"], -1.0), r["round"]))
        model_out = best["model"]
    return {
        "model": model_out,
        "summary": {"rounds": len(done), "student": [dict(r) for r in done]},
    }


def phase_ppo(rc: Recipe, name: str) -> dict[str, Any]:
    """Phases 4 and 5: a PPO run in ``RUN/<name>`` from the previous phase's model, resumed
    exactly when it has a checkpoint; stage 1 ends at the curriculum's promotion."""
    from drlth.checkpoint import find_latest

    run = rc.path(name)
    trainer = None
    if (run / "checkpoints").exists():
        try:
            find_latest(run / "checkpoints")
            trainer = Trainer.resume(run, **rc.factories)
            # validations recorded after that checkpoint are redone by the resumed run
            rc.manifest["validations"] = [
                v
                for v in rc.manifest["validations"]
                if v["phase"] != name or (v["update"] or 0) <= trainer.updates
            ]
        except CheckpointError:
            shutil.rmtree(run)  # killed before its first checkpoint: start it again
    if trainer is None:
        prev = rc.previous_model(name)
        pcfg = phase_train_config(rc.cfg, name, None if prev is None else str(rc.path(prev)))
        trainer = Trainer.create(pcfg, run, **rc.factories)
    trainer.logger.phase = name
    stop_on_promotion = name == "ppo_stage1" and len(trainer.cfg.curriculum.stages) > 1
    sel = rc.rcfg.selection
    stage_env = trainer.cfg.curriculum.stages[trainer.curriculum.stage]

    def scale() -> float:
        return trainer.normalizer.scale if trainer.normalizer is not None else 1.0

    cur = trainer.cfg.curriculum
    same_validation = rc.selection_env_ids() == (stage_env,) and (
        cur.validation_episodes,
        cur.validation_seed_offset,
    ) == (sel.episodes, sel.seed_offset)
    last = {"per_env": None}  # a validation the curriculum ran on the last update

    def last_selected() -> int:
        ups = [v["update"] or 0 for v in rc.manifest["validations"] if v["phase"] == name]
        return max(ups, default=0)

    def select_now() -> None:
        rc.select(
            name,
            trainer.model,
            update=trainer.updates,
            global_step=trainer.global_step,
            value_scale=scale(),
            per_env=last["per_env"],
        )

    def callback(row: dict[str, Any]) -> bool:
        finite = math.isfinite(row["val_sr"]) and same_validation
        last["per_env"] = {stage_env: row["val_sr"]} if finite else None
        if stop_on_promotion and trainer.curriculum.stage > 0:
            return True  # promoted: the phase ends (its last validation follows)
        # every validation the curriculum runs counts (it is free); else every_updates
        if finite or trainer.updates - last_selected() >= sel.every_updates:
            select_now()
        return False

    try:
        if not (stop_on_promotion and trainer.curriculum.stage > 0):
            deadline = rc.deadline(name)
            trainer.train(
                max_updates=rc.max_updates,
                max_seconds=None if deadline is None else deadline - time.perf_counter(),
                callback=callback,
                desc=name,
            )
        rel = rc.save_model(trainer.model, f"{name}/model", scale())
        if not rc.validated(name, None, trainer.updates):
            select_now()
        summary = {
            "updates": trainer.updates,
            "global_step": trainer.global_step,
            "stage": trainer.curriculum.stage,
            "promoted": stop_on_promotion and trainer.curriculum.stage > 0,
        }
    finally:
        trainer.close()
    return {"model": rel, "run": name, "summary": summary}
