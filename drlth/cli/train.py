"""``drlth train CONFIG [--set KEY.PATH=VALUE ...] [--resume RUN] [--out DIR] [--max-minutes M]``:
train with the algorithm the config names (``algo:``, :mod:`drlth.rl.algorithms`): PPO by
default, or the whole one-command recipe when CONFIG has a ``recipe:`` section
(:mod:`drlth.rl.recipe`: teacher demonstrations, behaviour cloning, DAgger, PPO stage 1, PPO
stage 2); ``algo: rgl`` trains RGL."""

from __future__ import annotations


def register(sub) -> None:
    """Add the ``train`` sub-command."""
    p = sub.add_parser(
        "train",
        help="train a policy with PPO (curriculum, checkpoints, logs); a config with a recipe "
        "section runs demonstrations, BC, DAgger and PPO in one command; algo: rgl trains RGL",
    )
    p.add_argument("config", help="YAML training config (unknown keys are errors)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        help="override one config value (YAML), e.g. --set ppo.n_epochs=2; repeatable, "
        "checked as strictly as the file",
    )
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


def run(args) -> int:
    """Handler of ``drlth train``."""
    from drlth.rl.algorithms import TrainRequest, load_train_config, train

    algo, cfg = load_train_config(args.config, args.overrides)
    request = TrainRequest(
        config_path=args.config,
        out=args.out,
        resume=args.resume,
        town=args.town,
        scenario=args.scenario,
        max_updates=args.max_updates,
        max_minutes=args.max_minutes,
    )
    print(train(algo, cfg, request))
    return 0
