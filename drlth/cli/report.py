"""``drlth report``: Tables II-IV (Markdown, LaTeX, CSV) and the figures from run folders."""

from __future__ import annotations

import sys


def register(sub) -> None:
    """Add the ``report`` sub-command."""
    p = sub.add_parser("report", help="tables and figures from evaluation and training runs")
    p.add_argument("--runs", nargs="+", required=True, help="eval and training run folders")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=run)


def run(args) -> int:
    """Handler of ``drlth report``."""
    from drlth.eval.report import build_report
    from drlth.paths import output_dir

    output_dir(args.out, "--out folder")

    for msg in build_report(args.runs, args.out):
        print(msg, file=sys.stderr if msg.startswith("skipped") else sys.stdout)
    return 0
