"""``drlth bench sim|train|policy|deploy|perception``: benchmarks that print figures
(``--json`` for tools)."""

from __future__ import annotations

import importlib
import json


def _print(result: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:>28}: {v}")


def _run(module: str):
    def handler(args) -> int:
        mod = importlib.import_module(module)
        result = mod.run(args)
        _print(result, args.json)
        return 0

    return handler


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="benchmarks: simulator, training loop, policy latency, robot runtime, perception",
    )
    bsub = p.add_subparsers(dest="bench", metavar="WHAT", required=True)
    for name in ("sim", "train", "policy", "deploy", "perception"):
        module = f"drlth.bench.{name}"
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name == module:
                continue
            raise
        bp = bsub.add_parser(name, help=(mod.__doc__ or "").strip().splitlines()[0])
        bp.add_argument("--json", action="store_true", help="print one JSON object")
        mod.add_arguments(bp)
        bp.set_defaults(func=_run(module))
