"""``drlth train CONFIG [--resume RUN] [--out DIR] [--max-minutes M]``: train with PPO."""

from __future__ import annotations

import time
from pathlib import Path


def register(sub) -> None:
    """Add the ``train`` sub-command."""
    p = sub.add_parser("train", help="train a policy with PPO (curriculum, checkpoints, logs)")
    p.add_argument("config", help="YAML TrainConfig (unknown keys are errors)")
    p.add_argument("--resume", metavar="RUN", help="continue the run in directory RUN")
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/<config>-<time>)")
    p.add_argument(
        "--max-updates", type=int, default=None, help="stop after this many updates (for tests)"
    )
    p.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="stop (with a checkpoint) after the update that passes this wall time",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    """Handler of ``drlth train``."""
    from drlth.config import load_dataclass, read_yaml
    from drlth.rl.config import TrainConfig
    from drlth.rl.trainer import Trainer

    cfg = load_dataclass(TrainConfig, read_yaml(args.config))
    if args.resume:
        trainer = Trainer.resume(args.resume, cfg=cfg)
    else:
        out = args.out or f"runs/{Path(args.config).stem}-{time.strftime('%Y%m%d-%H%M%S')}"
        trainer = Trainer.create(cfg, out)
    try:
        max_s = None if args.max_minutes is None else 60.0 * args.max_minutes
        trainer.train(max_updates=args.max_updates, max_seconds=max_s)
    finally:
        trainer.close()
    print(f"run: {trainer.run_dir} ({trainer.global_step} env steps, {trainer.updates} updates)")
    return 0
