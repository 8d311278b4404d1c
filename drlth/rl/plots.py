"""Learning-curve figure of a run's ``progress.csv`` (docs/figures/train_*.png).

``python -m drlth.rl.plots RUN/progress.csv OUT.png [--title TITLE]`` draws, against
env steps: the mean episode return and the success rate of the episodes finished
in each update (light) with their moving averages over ``smooth`` updates (dark),
and the stage of the curriculum (shaded after a promotion).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np


def read_progress(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a ``progress.csv`` as float arrays (non-numeric columns are dropped)."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out: dict[str, np.ndarray] = {}
    if not rows:
        return out
    for key in rows[0]:
        try:
            out[key] = np.array([float(r[key]) if r[key] != "" else np.nan for r in rows])
        except ValueError:
            continue
    return out


def moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Trailing mean over the last ``n`` finite values (NaNs skipped), same length as ``x``."""
    out = np.full(len(x), np.nan)
    for i in range(len(x)):
        w = x[max(0, i - n + 1) : i + 1]
        w = w[np.isfinite(w)]
        if w.size:
            out[i] = w.mean()
    return out


def plot_learning_curve(
    csv_path: str | Path, out_png: str | Path, title: str = "", smooth: int = 10
) -> Path:
    """Write the two-panel learning curve (return, success rate) of a run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = read_progress(csv_path)
    steps = d["global_step"]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for ax, key, label in (
        (axes[0], "return_mean", "episode return"),
        (axes[1], "sr", "success rate"),
    ):
        ax.plot(steps, d[key], color="C0", alpha=0.3, lw=1, label="per update")
        ax.plot(steps, moving_average(d[key], smooth), color="C0", lw=2, label=f"mean of {smooth}")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if "stage" in d and np.any(d["stage"] > 0):
            first = steps[np.argmax(d["stage"] > 0)]
            ax.axvspan(first, steps[-1], color="C1", alpha=0.1, label="stage 2 (crowded)")
    axes[1].set_ylim(-0.02, 1.02)
    axes[1].set_xlabel("env steps")
    axes[0].legend(loc="lower right", fontsize=8)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m drlth.rl.plots CSV PNG [--title T] [--smooth N]``."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("csv")
    p.add_argument("png")
    p.add_argument("--title", default="")
    p.add_argument("--smooth", type=int, default=10)
    a = p.parse_args(argv)
    print(plot_learning_curve(a.csv, a.png, a.title, a.smooth))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
