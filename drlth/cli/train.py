"""``drlth train CONFIG [--resume RUN] [--out DIR] [--max-minutes M]``: train with PPO, or
run the whole one-command recipe when CONFIG has a ``recipe:`` section (:mod:`drlth.rl.recipe`:
teacher demonstrations, behaviour cloning, DAgger, PPO stage 1, PPO stage 2)."""

from __future__ import annotations

import re
import time
from dataclasses import replace
from pathlib import Path

from drlth.errors import ConfigError


def register(sub) -> None:
    """Add the ``train`` sub-command."""
    p = sub.add_parser(
        "train",
        help="train a policy with PPO (curriculum, checkpoints, logs); a config with a recipe "
        "section runs demonstrations, BC, DAgger and PPO in one command",
    )
    p.add_argument("config", help="YAML TrainConfig (unknown keys are errors)")
    p.add_argument("--resume", metavar="RUN", help="continue the run in directory RUN")
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/<config>-<time>)")
    p.add_argument(
        "--town",
        help="train on this packaged or imported town: each curriculum stage "
        "DRLTH/<Town>-Stage<k>-v0 or -Task<k>-v0 becomes DRLTH/TOWN-Task<k>-v0",
    )
    p.add_argument(
        "--scenario",
        metavar="FILE",
        help="YAML mapping of scenario fields overriding every stage's (env_kwargs.scenario)",
    )
    p.add_argument(
        "--max-updates",
        type=int,
        default=None,
        help="stop after this many updates (for tests; a recipe: per PPO phase)",
    )
    p.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="stop (with a checkpoint) after the update that passes this wall time; a recipe: "
        "its whole wall-time budget, split over the phases (recipe.max_minutes)",
    )
    p.set_defaults(func=run)


_STAGE_ID = re.compile(r"^DRLTH/(?P<town>.+)-(?:Task|Stage)(?P<k>[0-9]+)-v0$")


def with_town_and_scenario(cfg, town: str | None, scenario_file: str | None):
    """``cfg`` with its curriculum moved to ``town`` and ``scenario_file`` merged into
    ``env_kwargs["scenario"]``; then every stage is checked (town known, overrides valid,
    routes fit) before a run directory is made.

    Stage k of the paper's curriculum is Task k on Town02, so ``--town NAME`` maps
    ``DRLTH/<Town>-Stage<k>-v0`` and ``DRLTH/<Town>-Task<k>-v0`` to ``DRLTH/NAME-Task<k>-v0``.
    :raises ConfigError: a stage without a town (a density level) or an unknown town.
    """
    from drlth.envs.registration import env_scenario

    stages = cfg.curriculum.stages
    if town is not None:
        moved = []
        for env_id in stages:
            m = _STAGE_ID.match(env_id)
            if m is None:
                raise ConfigError(
                    f"--town: curriculum stage {env_id!r} names no town and task "
                    "(expected DRLTH/<Town>-Task<k>-v0 or DRLTH/<Town>-Stage<k>-v0)"
                )
            moved.append(f"DRLTH/{town}-Task{m['k']}-v0")
        stages = tuple(moved)
        cfg = replace(cfg, curriculum=replace(cfg.curriculum, stages=stages))
    env_kwargs = dict(cfg.env_kwargs)
    if scenario_file is not None:
        from drlth.sim.towns import read_scenario_file

        env_kwargs["scenario"] = {
            **env_kwargs.get("scenario", {}),
            **read_scenario_file(scenario_file),
        }
        cfg = replace(cfg, env_kwargs=env_kwargs)
    for env_id in stages:
        env_scenario(env_id, env_kwargs.get("scenario"))
    return cfg


def _check_run_dir(out: str) -> None:
    """A new run folder must be creatable: its parent is made (or a clear error) now."""
    from drlth.errors import ConfigError
    from drlth.paths import output_dir

    if Path(out).exists() and not Path(out).is_dir():
        raise ConfigError(f"--out {out} is a file, not a run folder")
    output_dir(Path(out).parent, "folder of --out")


def run(args) -> int:
    """Handler of ``drlth train``."""
    from drlth.config import load_dataclass, read_yaml
    from drlth.rl.config import TrainConfig

    cfg = load_dataclass(TrainConfig, read_yaml(args.config))
    cfg = with_town_and_scenario(cfg, args.town, args.scenario)
    recipe_run = args.resume is not None and (Path(args.resume) / "recipe.json").is_file()
    if args.resume and recipe_run != (cfg.recipe is not None):
        raise ConfigError(
            f"run {args.resume} is {'a recipe' if recipe_run else 'a PPO-only'} run but "
            f"{args.config} {'has no' if recipe_run else 'has a'} recipe section; resume with "
            "the run's own config"
        )
    if cfg.recipe is not None:
        return run_recipe(args, cfg)
    from drlth.rl.trainer import Trainer  # torch: after the cheap checks

    if args.resume:
        trainer = Trainer.resume(args.resume, cfg=cfg)
    else:
        out = args.out or f"runs/{Path(args.config).stem}-{time.strftime('%Y%m%d-%H%M%S')}"
        _check_run_dir(out)
        trainer = Trainer.create(cfg, out)
    try:
        max_s = None if args.max_minutes is None else 60.0 * args.max_minutes
        trainer.train(max_updates=args.max_updates, max_seconds=max_s)
    finally:
        trainer.close()
    print(f"run: {trainer.run_dir} ({trainer.global_step} env steps, {trainer.updates} updates)")
    return 0


def run_recipe(args, cfg) -> int:
    """``drlth train`` of a config with a ``recipe`` section."""
    from drlth.rl.recipe import Recipe

    kw = {"max_minutes": args.max_minutes, "max_updates": args.max_updates}
    if args.resume:
        recipe = Recipe.resume(args.resume, cfg=cfg, **kw)
    else:
        out = args.out or f"runs/{Path(args.config).stem}-{time.strftime('%Y%m%d-%H%M%S')}"
        _check_run_dir(out)
        recipe = Recipe.create(cfg, out, **kw)
    try:
        summary = recipe.run()
    finally:
        recipe.close()
    best, final = summary["best"], summary["final"]
    fsr = final.get("sr")
    print(
        f"run: {recipe.run_dir} (best/: {best['phase']}, validation SR {best['sr']:.3f}; "
        f"final/: {final['phase']}, validation SR {'-' if fsr is None else f'{fsr:.3f}'})"
    )
    return 0
