"""``drlth data export``: raw-sensor episodes as Cityscapes- and SemanticKITTI-format folders
(docs/PERCEPTION.md, "Data export")."""

from __future__ import annotations

import argparse


def _export(args: argparse.Namespace) -> int:
    from drlth.perception.data.export import export_dataset

    env_id = args.env_id or f"DRLTH/{args.town}-Task{args.task}-v0"

    def teacher(env):
        from drlth.rl.teacher import make_teacher

        return make_teacher(env).act

    bar = None
    if args.progress:
        from tqdm import tqdm

        bar = tqdm(total=args.frames, desc="export", unit="frame")

    def progress(n: int) -> None:
        if bar is not None:
            bar.update(n - bar.n)

    try:
        s = export_dataset(
            env_id,
            args.out,
            args.frames,
            teacher,
            envs=args.envs,
            every=args.every,
            seed=args.seed,
            weather=args.weather,
            episodes=args.episodes,
            split=args.split,
            image_size=args.size,
            yaw_jitter_deg=args.yaw_jitter,
            progress=progress,
        )
    finally:
        if bar is not None:
            bar.close()
    print(
        f"wrote {s.frames} frames of {s.episodes} episodes ({s.steps} control steps of "
        f"{env_id}): {s.camera} (Cityscapes format), {s.lidar} (SemanticKITTI format)"
    )
    return 0


def register(sub) -> None:
    """Add the ``data`` command group."""
    p = sub.add_parser("data", help="perception data: export rendered frames")
    dsub = p.add_subparsers(dest="data_command", metavar="WHAT", required=True)
    e = dsub.add_parser(
        "export",
        help="render episodes with the raw sensors into Cityscapes / SemanticKITTI folders",
        description=(
            "Drive episodes with the privileged teacher and write every --every-th state's raw "
            "camera image with its label image (OUT/camera, Cityscapes format) and LiDAR scan "
            "with its point labels and BEV target (OUT/lidar, SemanticKITTI format). OUT must "
            "be a new or empty folder. Same arguments, same files."
        ),
    )
    e.add_argument("--out", required=True, help="output folder (new or empty)")
    e.add_argument("--town", default="Town02", help="town of DRLTH/<TOWN>-Task<TASK>-v0")
    e.add_argument("--task", type=int, default=2, help="task of DRLTH/<TOWN>-Task<TASK>-v0")
    e.add_argument("--env-id", default=None, help="an env id instead of --town and --task")
    e.add_argument("--frames", type=int, default=200, help="frames to write in all")
    e.add_argument("--every", type=int, default=5, help="write every N-th control step")
    e.add_argument("--envs", type=int, default=4, help="episodes run side by side")
    e.add_argument(
        "--episodes", type=int, default=100, help="record at most this many episodes (<= 100)"
    )
    e.add_argument(
        "--weather",
        default="random",
        choices=("sunny", "night", "fog", "rain", "random"),
        help="weather of every episode (random: drawn per episode)",
    )
    e.add_argument("--seed", type=int, default=0, help="env i is seeded SEED + i")
    e.add_argument("--split", default="train", help="Cityscapes split folder (train, val, ...)")
    e.add_argument("--size", type=int, default=84, help="camera image side [pixels]")
    e.add_argument(
        "--yaw-jitter",
        type=float,
        default=0.0,
        help="render each frame turned on the spot by up to +-DEG (the driving is unchanged)",
    )
    e.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    e.set_defaults(func=_export)
