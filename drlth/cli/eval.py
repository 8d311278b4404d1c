"""``drlth eval``: evaluate a policy (planner or checkpoint) on towns x tasks or density levels."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def register(sub) -> None:
    """Add the ``eval`` sub-command."""
    p = sub.add_parser("eval", help="evaluate a policy: SR/AT/ALV/AAV/PS with intervals")
    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument("--policy", help="classical planner: dwa, orca, route")
    who.add_argument("--checkpoint", help="trained checkpoint directory")
    p.add_argument("--method", help="method label in the records (default: policy name)")
    p.add_argument(
        "--town",
        nargs="+",
        default=["Town02"],
        help="towns (Table II cells): packaged or imported (drlth maps list)",
    )
    p.add_argument(
        "--scenario",
        metavar="FILE",
        help="YAML mapping of scenario fields overriding every cell's (unknown keys are errors)",
    )
    p.add_argument(
        "--crowd",
        choices=("sidewalk", "road"),
        help="where the crowd walks: sidewalk (the tasks' default, CARLA-like walkers) or road "
        "(the harder crowded-road variant, as DRLTH/<Town>-Task2Crowded-v0)",
    )
    p.add_argument("--task", nargs="+", type=int, help="tasks 1 and/or 2 (Table II)")
    p.add_argument("--density", nargs="+", type=float, help="normalised densities 0.0..0.5")
    p.add_argument("--weather", default="", help="weather: sunny, night, fog, rain")
    p.add_argument(
        "--perception",
        choices=("geometric", "learned"),
        default="geometric",
        help="where the policy's masks come from: geometric (the simulator's, default) or "
        "learned (--erfnet / --bevnet on the raw camera and LiDAR)",
    )
    p.add_argument(
        "--erfnet",
        metavar="PATH",
        help="with --perception learned: ERFNet as .onnx, or a perception checkpoint or run "
        "(exported to ONNX first), e.g. checkpoints/perception/erfnet",
    )
    p.add_argument(
        "--bevnet",
        metavar="PATH",
        help="with --perception learned: the BEV network (as --erfnet), e.g. "
        "checkpoints/perception/bevnet",
    )
    p.add_argument("--episodes", type=int, default=20, help="episodes per cell (default 20)")
    p.add_argument("--seed-offset", type=int, default=0, help="first evaluation seed offset")
    p.add_argument(
        "--split",
        choices=("eval", "tuning"),
        default="eval",
        help="seed range: eval (1_000_000 + i) or tuning (990_000 + i, for tuning planners)",
    )
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes")
    p.add_argument("--out", help="folder for episodes.csv, trajectories/, summary.json")
    p.add_argument("--record-alphas", action="store_true", help="record the policy's alphas")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON record per cell")
    p.set_defaults(func=run)


def run(args) -> int:
    """Handler of ``drlth eval``."""
    from drlth.paths import output_dir

    if args.out:
        output_dir(args.out, "--out folder")
    from drlth.errors import ConfigError
    from drlth.eval.runner import PolicySpec

    if args.policy:
        pspec = PolicySpec("planner", args.policy)
    else:
        pspec = PolicySpec("checkpoint", args.checkpoint)
    if not args.task and args.density is None:
        raise ConfigError("give --task K (Table II cells) or --density D (Tables III/IV)")
    kwargs = {}
    if args.scenario:
        from drlth.sim.towns import read_scenario_file

        kwargs["scenario"] = read_scenario_file(args.scenario)
    if args.crowd:
        kwargs["scenario"] = {**kwargs.get("scenario", {}), "crowd": args.crowd}
    if args.perception == "geometric" and (args.erfnet or args.bevnet):
        raise ConfigError("--erfnet / --bevnet need --perception learned")
    if args.perception == "learned" and not (args.erfnet or args.bevnet):
        raise ConfigError("--perception learned needs --erfnet and/or --bevnet")
    with tempfile.TemporaryDirectory(prefix="drlth-eval-") as tmp:
        if args.perception == "learned":
            kwargs["perception"] = "learned"
            kwargs["learned"] = {
                name: onnx_file(path, Path(tmp) / f"{name}.onnx")
                for name, path in (("erfnet", args.erfnet), ("bevnet", args.bevnet))
                if path
            }
            check_networks(**kwargs["learned"])
        return _run(args, pspec, kwargs)


def check_networks(erfnet: str | None = None, bevnet: str | None = None) -> None:
    """Open the networks once here, so that a wrong file fails before any worker starts."""
    from drlth.envs.perception import LearnedPerceptionConfig, open_networks

    open_networks(LearnedPerceptionConfig(erfnet=erfnet, bevnet=bevnet), (84, 84))


def onnx_file(path: str, tmp: Path) -> str:
    """``path`` itself when it is an ``.onnx`` file; a perception checkpoint or run exported
    to ``tmp`` otherwise (absolute paths, so that the worker processes find them)."""
    from drlth.errors import ConfigError

    p = Path(path)
    if p.is_file():
        return str(p.resolve())
    if not p.is_dir():
        raise ConfigError(f"perception network not found: {path} (an .onnx file or a checkpoint)")
    from drlth.perception.checkpoint import load_network, network_name
    from drlth.perception.export import export_bevnet, export_erfnet

    model = load_network(p)
    name = network_name(model)
    export = {"erfnet": export_erfnet, "bevnet": export_bevnet}.get(name)
    if export is None:
        raise ConfigError(f"{path} holds a {name}; --erfnet / --bevnet take ERFNet or BevNet")
    export(model, tmp)
    return str(tmp.resolve())


def _run(args, pspec, kwargs) -> int:
    from drlth.envs.registration import env_scenario
    from drlth.errors import ConfigError
    from drlth.eval.records import json_record
    from drlth.eval.runner import EnvSpec, density_env_id, evaluate, task_env_id, write_outputs

    cells = []
    for d in args.density or []:
        if not 0.0 <= d <= 0.5 + 1e-9:
            raise ConfigError(f"--density must lie in [0, 0.5], got {d}")
        cells.append(
            EnvSpec(
                density_env_id(d),
                town="Town02",
                density=round(d, 1),
                weather=args.weather,
                kwargs=kwargs,
            )
        )
    for town in args.town if args.task else []:
        for k in args.task:
            if k not in (1, 2):
                raise ConfigError(f"--task must be 1 or 2, got {k}")
            cells.append(
                EnvSpec(
                    task_env_id(town, k), town=town, task=k, weather=args.weather, kwargs=kwargs
                )
            )
    for spec in cells:  # unknown towns, bad overrides, routes that do not fit: before any work
        env_scenario(spec.env_id, kwargs.get("scenario"))
    all_rows, sums = [], []
    for spec in cells:
        rows, s = evaluate(
            pspec,
            spec,
            episodes=args.episodes,
            seed_offset=args.seed_offset,
            workers=args.workers,
            out_dir=args.out,
            method=args.method,
            record_alphas=args.record_alphas,
            progress=not args.no_progress,
            split=args.split,
        )
        all_rows += rows
        sums.append(s)
        if args.json:
            print(json.dumps(json_record(s)), flush=True)
        else:
            cell = f"task {s['task']}" if s["task"] is not None else f"density {s['density']}"
            print(
                f"{s['method']:>8} {s['town']:>7} {cell:>11}: SR {s['success']}/{s['episodes']}"
                f" [{s['sr_lo']:.2f}, {s['sr_hi']:.2f}]  AT {s['at_s']:.2f} s  ALV"
                f" {s['alv']:.2f}  AAV {s['aav']:.2f}  PS {s['ps']:.3f}"
                f"  (collision {s['collision']}, timeout {s['timeout']})"
            )
    if args.out:
        write_outputs(args.out, all_rows, sums)
    return 0
