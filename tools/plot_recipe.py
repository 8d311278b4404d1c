"""Validation SR of one-command recipe runs against wall-clock minutes (docs/TRAINING.md).

Reads the ``recipe.csv`` logs that ``drlth train CONFIG`` writes (copies in docs/figures/),
one line per run, and draws Task 1 and Task 2 validation SR per phase against the run's
wall clock, with the phase boundaries of the first run.

    python tools/plot_recipe.py docs/figures/recipe_v3_s0.csv docs/figures/recipe_v3_s1.csv \
        --out docs/figures/recipe_v3_validation.png
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def read_validations(path: Path) -> tuple[list[dict], dict[str, float]]:
    """The validation rows (phase, minutes, mean SR) and each phase's end in minutes."""
    rows, ends = [], {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if r["event"] == "validation" and r["val_sr"]:
                rows.append(
                    {"phase": r["phase"], "min": float(r["wall_s"]) / 60, "sr": float(r["val_sr"])}
                )
            elif r["event"] == "phase_end" and r["wall_s"]:
                ends[r["phase"]] = float(r["wall_s"]) / 60
    if not rows:
        raise SystemExit(f"plot_recipe: {path} has no validation rows (is it a recipe.csv?)")
    return rows, ends


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", nargs="+", type=Path, help="recipe.csv of each run")
    ap.add_argument("--out", type=Path, required=True, help="PNG to write")
    ap.add_argument("--labels", nargs="*", help="one label per run (default: file stems)")
    args = ap.parse_args(argv)
    for p in args.csv:
        if not p.is_file():
            print(f"plot_recipe: no such file: {p}", file=sys.stderr)
            return 2
    if not args.out.parent.is_dir():
        print(f"plot_recipe: no folder for --out: {args.out.parent}", file=sys.stderr)
        return 2
    labels = args.labels or [p.stem for p in args.csv]
    if len(labels) != len(args.csv):
        print("plot_recipe: give one label per run", file=sys.stderr)
        return 2

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    first_ends = None
    for path, label in zip(args.csv, labels):
        rows, ends = read_validations(path)
        first_ends = first_ends or ends
        ax.plot([r["min"] for r in rows], [r["sr"] for r in rows], marker="o", label=label)
    for phase, end in (first_ends or {}).items():
        ax.axvline(end, color="0.8", lw=0.8, zorder=0)
        ax.text(end, 0.02, phase, rotation=90, ha="right", va="bottom", fontsize=7, color="0.4")
    ax.set_xlabel("wall clock [min] (2-core CPU, two runs side by side)")
    ax.set_ylabel("validation SR, mean of Task 1 and 2")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower center")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
