"""``python -m drlth.rl.rgl train CONFIG --out RUN`` / ``eval --checkpoint RUN --task 1 2``.

``eval`` runs the project's evaluation protocol (:mod:`drlth.eval.runner`: same seeds, same
episode loop, same metrics) on an RGL checkpoint, single process, and prints the same line as
``drlth eval`` (or JSON records with ``--json``).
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
    from drlth.eval.metrics import summarize
    from drlth.eval.records import json_record
    from drlth.eval.runner import EnvSpec, eval_seeds, make_env, run_episode, task_env_id
    from drlth.rl.rgl.policy import load_rgl_policy

    policy = load_rgl_policy(args.checkpoint)
    for town in args.town:
        for k in args.task:
            spec = EnvSpec(task_env_id(town, k), town=town, task=k)
            env = make_env(spec, policy.obs_keys)
            rows = []
            for s in eval_seeds(args.episodes, args.seed_offset):
                m, _traj, ret = run_episode(env, policy, s)
                rows.append({"seed": s, **m.__dict__, "return": ret})
            env.close()
            summ = {
                "method": args.method,
                "town": town,
                "task": k,
                "density": None,
                "weather": "",
                **summarize(rows, seed=args.seed_offset),
            }
            if args.json:
                print(json.dumps(json_record(summ)), flush=True)
            else:
                print(
                    f"{args.method:>8} {town:>7} task {k}: SR {summ['success']}/{summ['episodes']}"
                    f" [{summ['sr_lo']:.2f}, {summ['sr_hi']:.2f}]  AT {summ['at_s']:.2f} s  ALV"
                    f" {summ['alv']:.2f}  AAV {summ['aav']:.2f}  PS {summ['ps']:.3f}"
                    f"  (collision {summ['collision']}, timeout {summ['timeout']})",
                    flush=True,
                )
    return 0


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
