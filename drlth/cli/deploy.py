"""``drlth deploy safety-suite|replay``: the robot runtime offline."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _print(result: dict, as_json: bool, width: int) -> None:
    """One JSON object, or one ``key: value`` line per item, keys right-aligned."""
    if as_json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:>{width}}: {v}")


def _robot(args):
    from drlth.deploy.config import load_robot

    default = Path(__file__).resolve().parents[2] / "configs" / "robot" / "sim.yaml"
    return load_robot(args.robot or default)


def _suite(args: argparse.Namespace) -> int:
    from drlth.deploy.suite import SuiteConfig, safety_suite

    cfg = SuiteConfig(scenes=args.scenes, seed=args.seed, town=args.town, horizon_s=args.horizon)
    result = safety_suite(cfg, _robot(args))
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1))
    rows = result.pop("rows")
    _print(result, args.json, 36)
    if not args.json:
        print(f"{'rows':>36}: {len(rows)} (--out FILE writes them)")
    return 0


def _onnx_from(args, robot):
    """The .onnx file: --onnx, else --checkpoint exported to a temporary file, else the
    YAML's ``policy.onnx``."""
    from dataclasses import replace

    from drlth.errors import ConfigError

    if args.onnx and args.checkpoint:
        raise ConfigError("give at most one of --onnx FILE and --checkpoint DIR")
    path = args.onnx
    if args.checkpoint:
        import tempfile

        from drlth.deploy.onnx_export import export_onnx
        from drlth.policies import load_network

        path = str(Path(tempfile.mkdtemp(prefix="drlth-onnx-")) / "policy.onnx")
        export_onnx(load_network(args.checkpoint), path)
    if path:
        robot = replace(robot, policy=replace(robot.policy, onnx=str(path)))
    return robot


def _replay(args: argparse.Namespace) -> int:
    from drlth.deploy.bag import replay_bag

    robot = _onnx_from(args, _robot(args))
    summary = replay_bag(args.bag, robot, args.out, storage=args.storage)
    summary.pop("commands")
    _print(summary, args.json, 24)
    return 0


def _closed_loop(args: argparse.Namespace) -> int:
    import sys

    from drlth.deploy.simlink import closed_loop

    robot = _robot(args)
    if not args.checkpoint:
        args.checkpoint = str(Path(__file__).resolve().parents[2] / "checkpoints" / "drlth-town02")
    onnx = (
        args.onnx
        or _onnx_from(argparse.Namespace(onnx=None, checkpoint=args.checkpoint), robot).policy.onnx
    )

    def progress(name, seed, outcome):
        print(f"{name} seed {seed}: {outcome}", file=sys.stderr, flush=True)

    result = closed_loop(
        robot, onnx, args.checkpoint, town=args.town, task=args.task, episodes=args.episodes,
        seed_offset=args.seed_offset, progress=progress if not args.json else None,
    )  # fmt: skip
    _print(result, args.json, 26)
    return 0


def _foxglove(args: argparse.Namespace) -> int:
    from drlth.deploy.foxglove import bag_to_foxglove

    counts = bag_to_foxglove(args.bag, args.out, _robot(args))
    print(json.dumps({"out": args.out, "messages": counts}))
    return 0


def _record(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from drlth.deploy.bag import record_episode
    from drlth.deploy.navigator import Navigator
    from drlth.errors import ConfigError
    from drlth.sim.scenario import task_scenario

    if args.max_steps is not None and args.max_steps < 1:
        raise ConfigError("--max-steps must be >= 1")
    task_scenario(args.town, args.task)  # an unknown town or task first, before any export
    robot = _robot(args)
    if not (args.onnx or args.checkpoint or robot.policy.onnx):
        args.checkpoint = str(Path(__file__).resolve().parents[2] / "checkpoints" / "drlth-town02")
    robot = _onnx_from(args, robot)
    if args.no_safety:
        robot = replace(robot, safety=replace(robot.safety, enabled=False))
    summary = record_episode(
        args.out, robot, Navigator(robot), town=args.town, task=args.task, seed=args.seed,
        storage=args.storage, max_steps=args.max_steps, raw_sensors=args.raw_sensors,
    )  # fmt: skip
    summary.pop("commands")
    _print(summary, args.json, 12)
    return 0


def add_record_parser(sim_sub) -> None:
    """``drlth sim record`` (lives here, next to replay)."""
    r = sim_sub.add_parser("record", help="drive an episode with the Navigator, write a ROS 2 bag")
    r.add_argument("--town", default="Town02", help="town (default Town02)")
    r.add_argument("--task", type=int, default=1, help="Table I task, 1 or 2")
    r.add_argument("--seed", type=int, default=0, help="episode seed")
    r.add_argument("--out", required=True, help="output bag folder (must not exist)")
    r.add_argument("--robot", default=None, help="robot YAML (default configs/robot/sim.yaml)")
    r.add_argument("--onnx", default=None, help="exported policy (overrides policy.onnx)")
    r.add_argument(
        "--checkpoint", default=None, help="checkpoint to export (default: the shipped policy)"
    )
    r.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="bag storage")
    r.add_argument("--max-steps", type=int, default=None, help="stop after this many steps")
    r.add_argument("--no-safety", action="store_true", help="drive without the safety layer")
    r.add_argument(
        "--raw-sensors",
        action="store_true",
        help="also write the rendered RGB image and LiDAR cloud (Image, PointCloud2)",
    )
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.set_defaults(func=_record)


def register(sub) -> None:
    """Add the ``deploy`` sub-commands."""
    p = sub.add_parser(
        "deploy", help="robot runtime offline: safety suite, closed loop, bag replay, Foxglove"
    )
    dsub = p.add_subparsers(dest="deploy", metavar="WHAT", required=True)
    s = dsub.add_parser("safety-suite", help="hazard scenes, unsafe policy, layer on / off")
    s.add_argument("--scenes", type=int, default=200, help="number of scenes (default 200)")
    s.add_argument("--seed", type=int, default=0, help="seed of the scene draws")
    s.add_argument("--town", default="Town02", help="town (default Town02)")
    s.add_argument("--horizon", type=float, default=8.0, help="seconds per scene (default 8)")
    s.add_argument("--robot", default=None, help="robot YAML (default configs/robot/sim.yaml)")
    s.add_argument("--out", default=None, help="write the full result with per-scene rows")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=_suite)
    c = dsub.add_parser(
        "closed-loop", help="SR / AT of the Navigator (layer off, on) against drlth eval"
    )
    c.add_argument("--town", default="Town02", help="town (default Town02)")
    c.add_argument("--task", type=int, default=1, help="Table I task, 1 or 2")
    c.add_argument("--episodes", type=int, default=10, help="evaluation episodes (seeds)")
    c.add_argument("--seed-offset", type=int, default=0, help="first evaluation seed offset")
    c.add_argument("--checkpoint", default=None, help="checkpoint (default: the shipped one)")
    c.add_argument("--onnx", default=None, help="its export (default: exported now)")
    c.add_argument("--robot", default=None, help="robot YAML (default configs/robot/sim.yaml)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=_closed_loop)
    f = dsub.add_parser("foxglove", help="a recorded bag as an MCAP of Foxglove schemas")
    f.add_argument("bag", help="a bag of drlth sim record")
    f.add_argument("--out", required=True, help="output .mcap file (must not exist)")
    f.add_argument("--robot", default=None, help="robot YAML (default configs/robot/sim.yaml)")
    f.set_defaults(func=_foxglove)
    r = dsub.add_parser("replay", help="run the Navigator over a ROS 2 bag, write its commands")
    r.add_argument("bag", help="a ROS 2 bag folder (sqlite3 or MCAP storage)")
    r.add_argument("--robot", default=None, help="robot YAML (default configs/robot/sim.yaml)")
    r.add_argument("--onnx", default=None, help="exported policy (overrides policy.onnx)")
    r.add_argument("--checkpoint", default=None, help="checkpoint to export (needs torch)")
    r.add_argument("--out", required=True, help="output folder: a bag of commands and status")
    r.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="output storage")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.set_defaults(func=_replay)
