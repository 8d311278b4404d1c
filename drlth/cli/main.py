"""Entry point of the ``drlth`` command.

Sub-commands are registered by modules listed in :data:`COMMAND_MODULES`; each
module exposes ``register(subparsers)`` which adds its parser and sets
``func(args) -> int``. Heavy imports (torch, numba kernels) happen inside the
handlers, so ``drlth --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from drlth.errors import DrlthError

#: Module paths of the sub-command groups, in ``--help`` order.
COMMAND_MODULES = (
    "drlth.cli.maps",
    "drlth.cli.sim",
    "drlth.cli.train",
    "drlth.cli.eval",
    "drlth.cli.report",
    "drlth.cli.compare",
    "drlth.cli.bench",
    "drlth.cli.export",
    "drlth.cli.perception",
    "drlth.cli.deploy",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drlth", description="DRL-TH crowd navigation: simulate, train, evaluate, deploy."
    )
    from drlth import __version__

    parser.add_argument("--version", action="version", version=f"drlth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod_name in COMMAND_MODULES:
        try:
            mod = importlib.import_module(mod_name)
        except ModuleNotFoundError as exc:
            if exc.name == mod_name:
                continue  # sub-command not built yet
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except DrlthError as exc:
        print(f"drlth: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("drlth: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
