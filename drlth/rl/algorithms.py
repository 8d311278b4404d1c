"""Training algorithms by name: the ``algo:`` key of a training config, for ``drlth train``.

=======  =====================================================  ==============================
algo     config                                                 what ``drlth train`` runs
=======  =====================================================  ==============================
``ppo``  :class:`drlth.rl.config.TrainConfig` (the default)     PPO with the curriculum
                                                                (:class:`~drlth.rl.trainer.
                                                                Trainer`), or the one-command
                                                                recipe when the config has a
                                                                ``recipe:`` section
``rgl``  :class:`drlth.rl.rgl.config.RGLConfig`                 RGL: imitation warm start, then
                                                                value learning
=======  =====================================================  ==============================

:func:`load_train_config` reads a YAML config strictly (unknown keys and wrong types are
:class:`~drlth.errors.ConfigError`\\ s), after applying ``--set KEY.PATH=VALUE`` overrides
(:func:`apply_overrides`; the same strictness, since they go through the same loader), and
runs the algorithm's load-time checks (for PPO: the model names a registered network).
:func:`train` runs it. A new algorithm registers an :class:`Algorithm` in :data:`ALGORITHMS`.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from drlth.config import load_dataclass, read_yaml
from drlth.errors import ConfigError

__all__ = [
    "ALGORITHMS",
    "Algorithm",
    "TrainRequest",
    "apply_overrides",
    "load_train_config",
    "train",
]

#: The algorithm of a config without an ``algo:`` key.
DEFAULT_ALGO = "ppo"


@dataclass(frozen=True)
class TrainRequest:
    """What ``drlth train`` asks of an algorithm besides its config."""

    config_path: str
    """The YAML file (names the default run directory)."""
    out: str | None = None
    """Run directory of a new run (default ``runs/<config stem>-<time>``)."""
    resume: str | None = None
    """Run directory to continue."""
    town: str | None = None
    """Move the training envs to this town (``--town``)."""
    scenario: str | None = None
    """YAML file of scenario overrides (``--scenario``)."""
    max_updates: int | None = None
    """Stop after this many updates (PPO)."""
    max_minutes: float | None = None
    """Wall-time budget [min] (PPO)."""

    def run_dir(self) -> str:
        """``out`` or the default run directory of a new run."""
        return self.out or f"runs/{Path(self.config_path).stem}-{time.strftime('%Y%m%d-%H%M%S')}"


@dataclass(frozen=True)
class Algorithm:
    """One training algorithm of ``drlth train``."""

    name: str
    config_class: Callable[[], type]
    """The config dataclass (a function: its module may import torch)."""
    train: Callable[[Any, TrainRequest], str]
    """``(config, request) -> summary line``: runs (or resumes) a run."""
    check: Callable[[Any], Any] | None = None
    """Load-time checks beyond the dataclass's own; returns the (maybe adjusted) config."""


# ------------------------------------------------------------------ overrides
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def _parse_value(text: str) -> Any:
    """A ``--set`` value as YAML (``2``, ``true``, ``null``, ``[a, b]``, ``{k: v}``); a bare
    number YAML 1.1 leaves a string (``1e-4``) is a float."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set value {text!r} is not valid YAML ({exc})") from None
    if isinstance(value, str) and _NUMBER.match(value):
        return float(value)
    return value


def apply_overrides(data: dict[str, Any], items: Sequence[str]) -> dict[str, Any]:
    """``data`` with each ``KEY.PATH=VALUE`` of ``items`` set (nested mappings are made as
    needed; the values are YAML). The result is loaded as strictly as the file itself.

    :raises ConfigError: an item without ``=`` or key, or a path through a non-mapping.
    """
    out = _copy(data)
    for item in items:
        key, sep, text = item.partition("=")
        path = key.strip().split(".")
        if not sep or not all(path):
            raise ConfigError(f"--set {item!r}: expected KEY.PATH=VALUE, e.g. ppo.n_epochs=2")
        node = out
        for i, part in enumerate(path[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                where = ".".join(path[: i + 1])
                raise ConfigError(f"--set {item!r}: {where} is {child!r}, not a mapping")
            node = child
        node[path[-1]] = _parse_value(text)
    return out


def _copy(d: dict[str, Any]) -> dict[str, Any]:
    return {k: _copy(v) if isinstance(v, dict) else v for k, v in d.items()}


# ------------------------------------------------------------------ loading
def load_train_config(path: str | Path, overrides: Sequence[str] = ()) -> tuple[Algorithm, Any]:
    """The algorithm and its strictly loaded config of the YAML file ``path``.

    :param overrides: ``--set KEY.PATH=VALUE`` items, applied to the file's mapping first.
    :raises ConfigError: an unknown algorithm, key or model; a wrong type or value.
    """
    data = apply_overrides(read_yaml(path), overrides)
    name = data.get("algo", DEFAULT_ALGO)
    algo = ALGORITHMS.get(name) if isinstance(name, str) else None
    if algo is None:
        raise ConfigError(
            f"{path}: unknown algo {name!r}; choose one of {', '.join(sorted(ALGORITHMS))}"
        )
    try:
        cfg = load_dataclass(algo.config_class(), data)
    except ConfigError as exc:
        hit = [i for i in overrides if i.partition("=")[0].strip() in str(exc)]
        if hit:
            raise ConfigError(f"--set {hit[0]}: {exc}") from None
        raise
    if algo.check is not None:
        cfg = algo.check(cfg)
    return algo, cfg


def train(algo: Algorithm, cfg: Any, request: TrainRequest) -> str:
    """Run ``cfg`` with ``algo``; returns the summary line ``drlth train`` prints."""
    return algo.train(cfg, request)


# ------------------------------------------------------------------ shared steps
_STAGE_ID = re.compile(r"^DRLTH/(?P<town>.+)-(?:Task|Stage)(?P<k>[0-9]+)-v0$")


def move_to_town(env_id: str, town: str) -> str:
    """``DRLTH/<Town>-Stage<k>-v0`` or ``-Task<k>-v0`` as ``DRLTH/TOWN-Task<k>-v0`` (stage k of
    the paper's curriculum is Task k on Town02).

    :raises ConfigError: an id that names no town and task (a density level).
    """
    m = _STAGE_ID.match(env_id)
    if m is None:
        raise ConfigError(
            f"--town: env id {env_id!r} names no town and task "
            "(expected DRLTH/<Town>-Task<k>-v0 or DRLTH/<Town>-Stage<k>-v0)"
        )
    return f"DRLTH/{town}-Task{m['k']}-v0"


def merged_scenario(env_kwargs: dict[str, Any], scenario_file: str | None) -> dict[str, Any]:
    """``env_kwargs`` with the scenario overrides of ``scenario_file`` merged into its
    ``scenario`` mapping."""
    env_kwargs = dict(env_kwargs)
    if scenario_file is not None:
        from drlth.sim.towns import read_scenario_file

        env_kwargs["scenario"] = {
            **env_kwargs.get("scenario", {}),
            **read_scenario_file(scenario_file),
        }
    return env_kwargs


def check_envs(env_ids: Sequence[str], env_kwargs: dict[str, Any]) -> None:
    """Every env id known, its scenario overrides valid and its routes fitting its town:
    before a run directory is made."""
    from drlth.envs.registration import env_scenario

    for env_id in env_ids:
        env_scenario(env_id, env_kwargs.get("scenario"))


def check_run_dir(out: str) -> None:
    """A new run folder must be creatable: its parent is made (or a clear error) now."""
    from drlth.paths import output_dir

    if Path(out).exists() and not Path(out).is_dir():
        raise ConfigError(f"--out {out} is a file, not a run folder")
    output_dir(Path(out).parent, "folder of --out")


# ------------------------------------------------------------------ PPO
def with_town_and_scenario(cfg, town: str | None, scenario_file: str | None):
    """``cfg`` (a TrainConfig) with its curriculum moved to ``town`` and ``scenario_file``
    merged into ``env_kwargs["scenario"]``; then every stage is checked (town known,
    overrides valid, routes fit) before a run directory is made.

    :raises ConfigError: a stage without a town (a density level) or an unknown town.
    """
    stages = cfg.curriculum.stages
    if town is not None:
        stages = tuple(move_to_town(env_id, town) for env_id in stages)
        cfg = replace(cfg, curriculum=replace(cfg.curriculum, stages=stages))
    if scenario_file is not None:
        cfg = replace(cfg, env_kwargs=merged_scenario(cfg.env_kwargs, scenario_file))
    check_envs(stages, cfg.env_kwargs)
    return cfg


def _ppo_config() -> type:
    from drlth.rl.config import TrainConfig

    return TrainConfig


def _ppo_check(cfg):
    from drlth.models import MODELS

    name = cfg.model.get("name", "drlth")
    if name not in MODELS:
        raise ConfigError(f"model.name: unknown model {name!r}; registered: {', '.join(MODELS)}")
    return cfg


def _ppo_train(cfg, req: TrainRequest) -> str:
    cfg = with_town_and_scenario(cfg, req.town, req.scenario)
    recipe_run = req.resume is not None and (Path(req.resume) / "recipe.json").is_file()
    if req.resume and recipe_run != (cfg.recipe is not None):
        raise ConfigError(
            f"run {req.resume} is {'a recipe' if recipe_run else 'a PPO-only'} run but "
            f"{req.config_path} {'has no' if recipe_run else 'has a'} recipe section; resume "
            "with the run's own config"
        )
    if cfg.recipe is not None:
        return _recipe_train(cfg, req)
    from drlth.rl.trainer import Trainer  # torch: after the cheap checks

    if req.resume:
        trainer = Trainer.resume(req.resume, cfg=cfg)
    else:
        out = req.run_dir()
        check_run_dir(out)
        trainer = Trainer.create(cfg, out)
    try:
        max_s = None if req.max_minutes is None else 60.0 * req.max_minutes
        trainer.train(max_updates=req.max_updates, max_seconds=max_s)
    finally:
        trainer.close()
    return f"run: {trainer.run_dir} ({trainer.global_step} env steps, {trainer.updates} updates)"


def _recipe_train(cfg, req: TrainRequest) -> str:
    from drlth.rl.recipe import Recipe

    kw = {"max_minutes": req.max_minutes, "max_updates": req.max_updates}
    if req.resume:
        recipe = Recipe.resume(req.resume, cfg=cfg, **kw)
    else:
        out = req.run_dir()
        check_run_dir(out)
        recipe = Recipe.create(cfg, out, **kw)
    try:
        summary = recipe.run()
    finally:
        recipe.close()
    best, final = summary["best"], summary["final"]
    fsr = final.get("sr")
    return (
        f"run: {recipe.run_dir} (best/: {best['phase']}, validation SR {best['sr']:.3f}; "
        f"final/: {final['phase']}, validation SR {'-' if fsr is None else f'{fsr:.3f}'})"
    )


# ------------------------------------------------------------------ RGL
def _rgl_config() -> type:
    from drlth.rl.rgl.config import RGLConfig

    return RGLConfig


def _rgl_train(cfg, req: TrainRequest) -> str:
    import json

    unsupported = [
        flag
        for flag, value in (
            ("--resume", req.resume),
            ("--max-updates", req.max_updates),
            ("--max-minutes", req.max_minutes),
        )
        if value is not None
    ]
    if unsupported:
        raise ConfigError(f"algo rgl: {', '.join(unsupported)} is not supported (a run is short)")
    env_id = cfg.env_id if req.town is None else move_to_town(cfg.env_id, req.town)
    cfg = replace(cfg, env_id=env_id, env_kwargs=merged_scenario(cfg.env_kwargs, req.scenario))
    check_envs([cfg.env_id], cfg.env_kwargs)
    out = req.run_dir()
    check_run_dir(out)
    from drlth.rl.rgl.trainer import RGLTrainer  # torch: after the cheap checks

    tr = RGLTrainer(cfg, out)
    stats = tr.warm_start()
    print("warm start:", json.dumps(stats), flush=True)
    tr.train(progress=True)
    return f"run: {tr.save()} ({tr.env_steps} env steps, {tr.decisions} decisions)"


#: Algorithm name -> :class:`Algorithm` (the ``algo:`` key of a training config).
ALGORITHMS: dict[str, Algorithm] = {
    "ppo": Algorithm("ppo", _ppo_config, _ppo_train, _ppo_check),
    "rgl": Algorithm("rgl", _rgl_config, _rgl_train),
}
