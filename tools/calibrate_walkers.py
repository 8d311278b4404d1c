"""Calibrate the sidewalk crowd against Table II: ``python tools/calibrate_walkers.py``.

For each crossing share (``scenario.cross_factor``), DWA runs Town02 Task 1 and Task 2
on the tuning seeds (990,000 + i, never the evaluation seeds) and the script prints
its SR and its seconds per metre of route (mean over successes) on both tasks, the
Task 2 / Task 1 ratio of s/m (the paper's methods: 0.99-1.11), and the exposure of
Task 2 (:mod:`drlth.sim.exposure`). ``--json`` prints one record per share.
"""

from __future__ import annotations

import argparse
import json

from drlth.eval.runner import EnvSpec, PolicySpec, evaluate, tuning_seeds
from drlth.sim.exposure import measure_exposure
from drlth.sim.scenario import task_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--shares", type=float, nargs="+", default=[0.0, 0.1, 0.3])
    ap.add_argument("--town", default="Town02")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--policy", default="dwa")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    for share in args.shares:
        rec = {"town": args.town, "cross_factor": share, "policy": args.policy}
        for task in (1, 2):
            env = EnvSpec(
                f"DRLTH/{args.town}-Task{task}-v0",
                town=args.town,
                task=task,
                kwargs={"scenario": {"cross_factor": share}},
            )
            _, summ = evaluate(
                PolicySpec("planner", args.policy),
                env,
                episodes=args.episodes,
                workers=args.workers,
                progress=False,
                split="tuning",
            )
            rec[f"task{task}"] = {
                k: summ[k]
                for k in ("success", "episodes", "sr", "s_per_m", "at_s")
                + ("collision_pedestrian", "collision_vehicle", "collision_cyclist")
                + ("collision_static", "collision_offroad", "timeout")
                + ("ped_collision_standing_share",)
            }
        rec["s_per_m_ratio"] = rec["task2"]["s_per_m"] / rec["task1"]["s_per_m"]
        rec["exposure_task2"] = measure_exposure(
            task_scenario(args.town, 2, cross_factor=share), tuning_seeds(args.episodes)
        )
        if args.json:
            print(json.dumps(rec), flush=True)
        else:
            t1, t2 = rec["task1"], rec["task2"]
            print(
                f"cross {share:.2f}: task1 SR {t1['success']}/{t1['episodes']} "
                f"{t1['s_per_m']:.3f} s/m; task2 SR {t2['success']}/{t2['episodes']} "
                f"{t2['s_per_m']:.3f} s/m; ratio {rec['s_per_m_ratio']:.3f}; "
                f"entries/100m {rec['exposure_task2']['entries_per_100m']:.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
