"""Outcomes of the privileged teacher on the tuning (or evaluation) seeds of a task.

One episode per env of a vector env, each env seeded like ``drlth eval``'s single env
(seed ``base + i``), so the outcomes are comparable per seed with ``drlth eval --split``.

    python tools/eval_teacher.py --env DRLTH/Town02-Task2-v0 --episodes 20
"""

from __future__ import annotations

import argparse
import collections
import json

import numpy as np

import drlth.envs as de
from drlth.rl.teacher import TeacherConfig, make_teacher


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="DRLTH/Town02-Task2-v0")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--split", choices=["tuning", "eval"], default="tuning")
    p.add_argument("--set", nargs="*", default=[], help="TeacherConfig overrides k=v")
    a = p.parse_args(argv)
    base = 990_000 if a.split == "tuning" else 1_000_000
    over = {}
    for kv in a.set:
        k, v = kv.split("=", 1)
        over[k] = json.loads(v)
    cfg = TeacherConfig(**over)
    E = a.episodes
    env = de.make_vec(a.env, E)
    env.reset(seed=[base + i for i in range(E)])
    teacher = make_teacher(env, cfg)
    out = [None] * E
    while any(o is None for o in out):
        act = teacher.act()
        _, _, term, trunc, info = env.step(act)
        for e in np.flatnonzero(np.asarray(term) | np.asarray(trunc)):
            if out[e] is None:
                fi = info["final_info"][e]
                out[e] = (str(fi.get("outcome", "")), str(fi.get("collision", "")))
    c = collections.Counter(o[0] + (":" + o[1] if o[1] else "") for o in out)
    sr = sum(o[0] == "success" for o in out) / E
    print(
        json.dumps(
            {
                "env": a.env,
                "episodes": E,
                "sr": sr,
                "outcomes": dict(c),
                "failed_seeds": [base + i for i, o in enumerate(out) if o[0] != "success"],
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
