"""Learning curves of PPO runs from scratch (docs/TRAINING.md, "PPO from scratch").

Reads the ``progress.csv`` logs that ``drlth train`` writes (copies in docs/figures/), one
line per run: the training episodes' mean return (smoothed over ``--smooth`` updates) and
the deterministic validation SR (Task 1, 20 episodes on the validation seeds) against env
steps, with the issue's SR 0.5 bar.

    python tools/plot_scratch.py docs/figures/scratch_s0.csv docs/figures/scratch_s1.csv \
        docs/figures/scratch_s2.csv --out docs/figures/scratch_curves.png
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path


def read_progress(path: Path) -> dict[str, list[float]]:
    """Columns ``step``, ``ret`` (per update) and ``val_step``, ``val_sr`` (validations)."""
    out: dict[str, list[float]] = {"step": [], "ret": [], "val_step": [], "val_sr": []}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            step = float(r["global_step"])
            ret = float(r["return_mean"]) if r["return_mean"] not in ("", "nan") else math.nan
            out["step"].append(step)
            out["ret"].append(ret)
            if r.get("val_sr") not in (None, "", "nan"):
                out["val_step"].append(step)
                out["val_sr"].append(float(r["val_sr"]))
    if not out["step"]:
        raise ValueError(f"{path}: no updates logged")
    return out


def smooth(xs: list[float], n: int) -> list[float]:
    """Trailing mean over the last ``n`` finite values."""
    out, win = [], []
    for x in xs:
        if math.isfinite(x):
            win = (win + [x])[-n:]
        out.append(sum(win) / len(win) if win else math.nan)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("logs", nargs="+", type=Path, help="progress.csv of each run")
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
    p.add_argument("--smooth", type=int, default=10, help="updates in the return's mean")
    a = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_v) = plt.subplots(1, 2, figsize=(10, 3.6))
    for path in a.logs:
        try:
            d = read_progress(path)
        except (OSError, KeyError, ValueError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        m = [s / 1e6 for s in d["step"]]
        ax_r.plot(m, smooth(d["ret"], a.smooth), label=path.stem)
        ax_v.plot([s / 1e6 for s in d["val_step"]], d["val_sr"], "o-", ms=3, label=path.stem)
    ax_r.set_xlabel("env steps [M]")
    ax_r.set_ylabel(f"episode return (mean of {a.smooth} updates)")
    ax_v.axhline(0.5, color="grey", ls="--", lw=1)
    ax_v.set_xlabel("env steps [M]")
    ax_v.set_ylabel("validation SR, Task 1 (20 episodes)")
    ax_v.set_ylim(0, 1.02)
    for ax in (ax_r, ax_v):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("PPO from scratch, Town02 (configs/drlth_town02_scratch.yaml)")
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
