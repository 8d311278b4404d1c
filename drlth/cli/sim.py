"""``drlth sim info|render``: inspect and animate scenarios of the built-in simulator."""

from __future__ import annotations

import json

#: Help of the ``--town`` and ``--scenario`` options.
TOWN_HELP = "a packaged or imported town (drlth maps list); default Town02"
SCENARIO_HELP = "YAML mapping of scenario fields overriding the task's (unknown keys are errors)"
CROWD_HELP = "sidewalk (the tasks' default, CARLA-like walkers) or road (the crowded-road variant)"


def _env_id(args) -> str:
    if getattr(args, "density", None) is not None:
        return f"DRLTH/Density-{args.density:.1f}-v0"
    return f"DRLTH/{args.town}-Task{args.task}-v0"


def _overrides(args) -> dict:
    from drlth.sim.towns import read_scenario_file

    out = read_scenario_file(args.scenario) if getattr(args, "scenario", None) else {}
    if getattr(args, "crowd", None):
        out["crowd"] = args.crowd
    return out


def _info(args) -> int:
    import math

    import numpy as np
    from gymnasium.utils import seeding

    from drlth.envs.registration import env_scenario
    from drlth.maps import load_town
    from drlth.sim.scenario import TABLE_I, sample_route
    from drlth.sim.towns import longest_route_m

    sc = env_scenario(_env_id(args), _overrides(args))
    town = load_town(sc.town)
    lengths = []
    for seed in range(args.seeds):
        rng = seeding.np_random(seed)[0]
        rng.integers(0, 2**63 - 1)  # the world draws the episode seed first
        length = sc.route_length_m * (1.0 + sc.route_spread * float(rng.uniform(-1.0, 1.0)))
        lengths.append(sample_route(town, rng, length, sc.subgoal_spacing_m).length)
    row = TABLE_I.get((sc.town, args.task))
    longest = longest_route_m(town)
    rec = {
        "town": sc.town,
        "task": args.task,
        "pedestrians": sc.pedestrians,
        "cyclists": sc.cyclists,
        "vehicles": sc.vehicles,
        "parked_cars": sc.parked_cars,
        "barriers": sc.barriers,
        "mean_route_length_m": round(float(np.mean(lengths)), 2),
        "route_length_m": sc.route_length_m,
        "table_i_route_length_m": row[3] if row else None,
        "counts": "Table I" if row else "Town02's scaled by route length (docs/DECISIONS.md)",
        "longest_route_m": None if math.isinf(longest) else round(longest, 2),
        "seeds": args.seeds,
        "crowd": sc.crowd,
        "cross_factor": sc.cross_factor,
    }
    if args.exposure > 0:
        from drlth.seeds import tuning_seeds
        from drlth.sim.exposure import measure_exposure

        # a ghost robot drives the route through the crowd (drlth.sim.exposure), on the
        # first tuning seeds (never the evaluation seeds)
        exp = measure_exposure(sc, tuning_seeds(args.exposure))
        rec["exposure"] = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in exp.items()}
    if args.json:
        print(json.dumps(rec))
    else:
        for k, v in rec.items():
            if k == "longest_route_m" and v is None:
                v = "unbounded (the lane graph has loops)"
            if k == "exposure":
                for kk, vv in v.items():
                    print(f"{'exposure.' + kk:>24}: {vv}")
                continue
            print(f"{k:>24}: {v}")
    return 0


def _render(args) -> int:
    from drlth.paths import output_file

    output_file(args.out, (".gif", ".png"), "--out")  # before 300 steps of simulation
    import imageio.v2 as imageio
    import numpy as np
    from tqdm import tqdm

    import drlth.envs as envs
    from drlth.planners import make_planner

    env = envs.make(_env_id(args), render_mode="rgb_array", extra_obs=("ranges", "agents"),
                    weather=args.weather, scenario=_overrides(args))  # fmt: skip
    policy = make_planner(args.policy)
    obs, _ = env.reset(seed=args.seed)
    policy.reset(args.seed)
    frames = [env.render()]
    outcome = ""
    for _ in tqdm(range(args.steps), desc="render", unit="step"):
        obs, _, term, trunc, info = env.step(policy.act(obs))
        frames.append(env.render())
        if term or trunc:
            outcome = info["outcome"]
            break
    fps = int(round(1.0 / env.env_config.world.control_dt))
    if args.out.lower().endswith(".gif"):
        imageio.mimsave(
            args.out,
            [np.asarray(f) for f in frames[:: args.every]],
            duration=1000 * args.every / fps,
            loop=0,
        )
    else:
        imageio.imwrite(args.out, frames[-1])
    print(f"wrote {args.out}: {len(frames[:: args.every])} frames, outcome {outcome or 'running'}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("sim", help="inspect and render scenarios")
    s = p.add_subparsers(dest="sim", metavar="WHAT", required=True)
    pi = s.add_parser("info", help="scenario counts and mean route length over fixed seeds")
    pi.add_argument("--town", default="Town02", help=TOWN_HELP)
    pi.add_argument("--task", type=int, default=1)
    pi.add_argument("--scenario", metavar="FILE", help=SCENARIO_HELP)
    pi.add_argument("--crowd", choices=("sidewalk", "road"), help=CROWD_HELP)
    pi.add_argument(
        "--exposure",
        type=int,
        default=10,
        metavar="N",
        help="episodes of the exposure statistics (drlth.sim.exposure); 0: skip",
    )
    pi.add_argument("--seeds", type=int, default=50, help="routes sampled (seeds 0..N-1)")
    pi.add_argument("--json", action="store_true")
    pi.set_defaults(func=_info)
    pr = s.add_parser("render", help="animate an episode (top-down view + BEV + FPV) to a GIF")
    pr.add_argument("--town", default="Town02", help=TOWN_HELP)
    pr.add_argument("--task", type=int, default=1)
    pr.add_argument("--density", type=float, default=None, help="a density-sweep level instead")
    pr.add_argument("--scenario", metavar="FILE", help=SCENARIO_HELP)
    pr.add_argument("--crowd", choices=("sidewalk", "road"), help=CROWD_HELP)
    pr.add_argument("--seed", type=int, default=0)
    pr.add_argument("--policy", default="route", help="classical planner driving the robot")
    pr.add_argument("--weather", default="sunny")
    pr.add_argument("--steps", type=int, default=300, help="at most this many control steps")
    pr.add_argument("--every", type=int, default=2, help="keep every k-th frame")
    pr.add_argument("--out", default="scene.gif")
    pr.set_defaults(func=_render)
    from drlth.cli.deploy import add_record_parser

    add_record_parser(s)
