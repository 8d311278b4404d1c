"""``drlth perception train-teacher | train-student | train-bev | eval | export``: the learned
perception networks (docs/PERCEPTION.md).

Training commands read a strict YAML config (:mod:`drlth.perception.trainconfig`; unknown
keys are errors, ``--set KEY.PATH=VALUE`` overrides as strictly) and write a run directory;
``--resume RUN`` continues a run from its newest checkpoint. The output path is checked before
any data is read.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from drlth.errors import ConfigError

#: sub-command -> (training kind, help).
TRAIN_COMMANDS = {
    "train-teacher": ("teacher", "train the SegFormer teacher on image / label pairs"),
    "train-student": ("student", "train the ERFNet student from labels and a teacher"),
    "train-bev": ("bev", "train the BEV network on labelled point clouds"),
}


def _check_run_out(out: str) -> None:
    from drlth.paths import output_dir

    p = Path(out)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"--out {out} is a file, not a run folder")
    output_dir(p.parent if str(p.parent) else Path("."), "folder of --out")
    if (p / "checkpoints").exists():
        raise ConfigError(f"{out} already holds a run; use --resume {out}")


def _train(kind: str):
    def handler(args: argparse.Namespace) -> int:
        from drlth.config import load_dataclass, read_yaml
        from drlth.rl.algorithms import apply_overrides

        if args.threads is not None:
            import torch

            torch.set_num_threads(args.threads)
        if args.resume:
            if args.config or args.overrides or args.out:
                raise ConfigError(
                    "--resume RUN takes the run's own config: give no CONFIG, --set or --out"
                )
            from drlth.perception.train import resume

            last = resume(args.resume)
            print(f"resumed {args.resume}: {last}")
            return 0
        if not args.config:
            raise ConfigError(f"perception {args.command_name}: give a CONFIG (or --resume RUN)")
        from drlth.perception.trainconfig import TRAIN_CONFIGS

        data = apply_overrides(read_yaml(args.config), args.overrides)
        cfg = load_dataclass(TRAIN_CONFIGS[kind], data)
        out = args.out or f"runs/perception-{kind}-{time.strftime('%Y%m%d-%H%M%S')}"
        _check_run_out(out)
        from drlth.perception.train import train

        last = train(kind, cfg, out)
        print(f"trained {kind}: {last}")
        return 0

    return handler


def _eval(args: argparse.Namespace) -> int:
    from drlth.paths import output_file

    if args.out:
        output_file(args.out, (".json",), "--out")
    if args.threads is not None:
        import torch

        torch.set_num_threads(args.threads)
    from drlth.perception.evaluate import evaluate_checkpoint

    result = evaluate_checkpoint(
        args.checkpoint,
        args.data,
        split=args.split,
        cities=_names(args.cities),
        sequences=_names(args.sequences),
        target=args.target,
        empty_cells=args.empty_cells,
        offset=args.offset,
        crop=args.crop,
        batch_size=args.batch_size,
        progress=not args.json,
    )
    text = json.dumps(result)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if args.json:
        print(text)
    else:
        _print_table(result)
    return 0


def _names(text: str | None) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip()) if text else ()


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.4f}"


def _print_table(r: dict) -> None:
    print(f"{r['network']} on {r['data']}: {r['frames']} frames")
    print(f"{'group':<18} {'mIoU':>8} {'IoU not':>8} {'IoU trav':>8} {'pixels':>10}")
    rows = [("all", r)]
    for tag in ("weather", "town"):
        rows += [(f"{tag}={k}", v) for k, v in r.get(f"per_{tag}", {}).items()]
    for name, v in rows:
        print(
            f"{name:<18} {_fmt(v['miou']):>8} {_fmt(v['iou'][0]):>8} {_fmt(v['iou'][1]):>8} "
            f"{v['pixels']:>10}"
        )


def _export(args: argparse.Namespace) -> int:
    from drlth.paths import output_file

    output_file(args.out, (".onnx",), "--out")
    import numpy as np
    import onnxruntime as ort
    import torch

    from drlth.perception.checkpoint import load_network, network_name
    from drlth.perception.export import export_bevnet, export_erfnet

    model = load_network(args.checkpoint)
    name = network_name(model)
    rng = np.random.default_rng(args.seed)
    if name == "erfnet":
        data = export_erfnet(model, args.out)
        c = model.cfg
        feed = {"image": rng.random((1, 3, c.image_height, c.image_width), np.float32)}
        with torch.no_grad():
            ref = model(torch.from_numpy(feed["image"])).numpy()
    elif name == "bevnet":
        data = export_bevnet(model, args.out)
        pts = ((rng.random((1, 2000, 4)) * 2 - 1) * [15, 15, 2, 1]).astype(np.float32)
        feed = {"points": pts, "mask": np.ones((1, 2000), bool)}
        with torch.no_grad():
            ref = model(torch.from_numpy(pts), torch.from_numpy(feed["mask"])).numpy()
    else:
        raise ConfigError(f"perception export: {name} is not exported (erfnet and bevnet are)")
    sess = ort.InferenceSession(data, providers=["CPUExecutionProvider"])
    err = float(np.abs(sess.run(None, feed)[0] - ref).max())
    print(f"wrote {args.out} ({len(data) / 1e6:.1f} MB, {name}); |ORT - torch| = {err:.1e}")
    return 0


def register(sub) -> None:
    """Add the ``perception`` command group."""
    p = sub.add_parser(
        "perception", help="learned perception: train the teacher, student, BEV net; eval, export"
    )
    psub = p.add_subparsers(dest="perception", metavar="WHAT", required=True)
    for cmd, (kind, help_) in TRAIN_COMMANDS.items():
        t = psub.add_parser(cmd, help=help_)
        t.add_argument("config", nargs="?", help="YAML config (unknown keys are errors)")
        t.add_argument(
            "--set",
            dest="overrides",
            action="append",
            default=[],
            metavar="KEY.PATH=VALUE",
            help="override one config value (YAML), e.g. --set optim.epochs=2; repeatable",
        )
        t.add_argument("--out", help=f"run directory (default runs/perception-{kind}-<time>)")
        t.add_argument("--resume", metavar="RUN", help="continue the run in directory RUN")
        t.add_argument("--threads", type=int, default=None, help="torch CPU threads")
        t.set_defaults(func=_train(kind), command_name=cmd)
    e = psub.add_parser("eval", help="mIoU (traversable vs not) of a checkpoint on a folder")
    e.add_argument("--checkpoint", required=True, help="perception checkpoint or run directory")
    e.add_argument(
        "--data", required=True, help="Cityscapes-format (images) or SemanticKITTI-format root"
    )
    e.add_argument("--split", default="val", help="Cityscapes split folder (default val)")
    e.add_argument("--cities", default=None, help="comma-separated cities (default: all)")
    e.add_argument("--sequences", default=None, help="comma-separated sequences (default: all)")
    e.add_argument("--target", choices=("points", "maps"), default=None, help="BEV target")
    e.add_argument(
        "--empty-cells", choices=("ignore", "negative"), default=None, help="BEV empty cells"
    )
    e.add_argument("--offset", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"))
    e.add_argument("--crop", choices=("none", "center"), default="none", help="image crop")
    e.add_argument("--batch-size", type=int, default=16)
    e.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.add_argument("--out", default=None, help="also write the JSON to this .json file")
    e.set_defaults(func=_eval)
    x = psub.add_parser("export", help="export an ERFNet or BEV-network checkpoint to ONNX")
    x.add_argument("--checkpoint", required=True, help="perception checkpoint or run directory")
    x.add_argument("--out", required=True, help="output .onnx file")
    x.add_argument("--seed", type=int, default=0, help="seed of the ORT-vs-torch check input")
    x.set_defaults(func=_export)
