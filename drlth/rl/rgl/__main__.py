"""``python -m drlth.rl.rgl train CONFIG --out RUN`` / ``eval --checkpoint RUN --task 1 2``.

``eval`` is a thin alias of ``drlth eval --checkpoint RUN --workers 1 --method rgl``
(``drlth.rl.checkpoint.load_policy`` loads RGL checkpoints), kept for older commands.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from drlth.errors import DrlthError


def _train(args) -> int:
    from drlth.config import load_dataclass, read_yaml
    from drlth.rl.rgl.config import RGLConfig
    from drlth.rl.rgl.trainer import RGLTrainer

    cfg = load_dataclass(RGLConfig, read_yaml(args.config))
    out = args.out or f"runs/rgl-{time.strftime('%Y%m%d-%H%M%S')}"
    tr = RGLTrainer(cfg, out)
    stats = tr.warm_start()
    print("warm start:", json.dumps(stats), flush=True)
    tr.train(progress=True)
    print(f"run: {tr.save()} ({tr.env_steps} env steps, {tr.decisions} decisions)")
    return 0


def _eval(args) -> int:
    """``drlth eval --checkpoint CKPT --workers 1 --method rgl ...`` (the same protocol)."""
    from drlth.cli.main import main as drlth_main

    argv = ["eval", "--checkpoint", args.checkpoint, "--town", *args.town, "--task"]
    argv += [str(k) for k in args.task]
    argv += ["--episodes", str(args.episodes), "--seed-offset", str(args.seed_offset)]
    argv += ["--method", args.method, "--workers", "1", "--no-progress"]
    if args.json:
        argv.append("--json")
    return drlth_main(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(prog="python -m drlth.rl.rgl", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="warm start + value learning")
    t.add_argument("config")
    t.add_argument("--out")
    t.set_defaults(func=_train)
    e = sub.add_parser("eval", help="evaluate an RGL checkpoint on Table II cells")
    e.add_argument("--checkpoint", required=True)
    e.add_argument("--town", nargs="+", default=["Town02"])
    e.add_argument("--task", nargs="+", type=int, default=[1, 2])
    e.add_argument("--episodes", type=int, default=20)
    e.add_argument("--seed-offset", type=int, default=0)
    e.add_argument("--method", default="rgl")
    e.add_argument("--json", action="store_true")
    e.set_defaults(func=_eval)
    args = p.parse_args(argv)
    try:
        return int(args.func(args))
    except DrlthError as exc:
        print(f"drlth: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
