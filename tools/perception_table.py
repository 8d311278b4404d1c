"""The mIoU tables of docs/PERCEPTION.md from the JSON files of ``tools/perception_train.sh``.

``python tools/perception_table.py RUNS/eval [--prior FILE.jsonl]`` prints two Markdown
tables, one row per test set (town, weather): the FPV networks (the teacher, the shipped
student, the 10 %-label students with and without the teacher) and the BEV network, plus a
mean row per town and the sunny mean of the unseen towns. ``--prior`` adds the fixed-mask
baseline column (``tools/perception_prior_baseline.py TRAIN TEST... --split test``'s lines).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

FPV = ("teacher", "student", "student-10pct", "student-10pct-labels-only")
TOWNS = ("town01", "town02", "town03", "town07")
WEATHERS = ("sunny", "night", "fog", "rain")


def load(d: Path, net: str, name: str) -> float | None:
    p = d / f"{net}-{name}.json"
    return json.loads(p.read_text())["miou"] if p.is_file() else None


def fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def mean(xs: list[float | None]) -> float | None:
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("eval_dir", type=Path)
    ap.add_argument("--prior", type=Path, help="fixed-mask baseline lines (JSON per line)")
    args = ap.parse_args()
    prior: dict[str, float] = {}
    if args.prior:
        for line in args.prior.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                prior[Path(r["data"]).parent.name] = r["all"]
    cols = [*FPV, "fixed mask"] if prior else list(FPV)
    for title, nets in (("FPV (camera)", cols), ("BEV (LiDAR)", ["bev"])):
        print(f"\n{title}\n")
        print("| test set | " + " | ".join(nets) + " |")
        print("|---|" + "---:|" * len(nets))
        per: dict[tuple[str, str], list] = {}
        for town in TOWNS:
            for w in WEATHERS:
                name = f"{town}-{w}"
                vals = [prior.get(name) if n == "fixed mask" else load(args.eval_dir, n, name)
                        for n in nets]  # fmt: skip
                if all(v is None for v in vals):
                    continue
                for n, v in zip(nets, vals):
                    per.setdefault((n, town), []).append(v)
                    per.setdefault((n, w), []).append(v)
                    if w == "sunny" and town != "town02":
                        per.setdefault((n, "unseen-sunny"), []).append(v)
                print(f"| {town.title()} {w} | " + " | ".join(fmt(v) for v in vals) + " |")
        for key in (*TOWNS, *WEATHERS, "unseen-sunny"):
            if any((n, key) in per for n in nets):
                label = {"unseen-sunny": "Town01/03/07 sunny"}.get(key, key.title())
                row = [fmt(mean(per.get((n, key), []))) for n in nets]
                print(f"| **mean {label}** | " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
