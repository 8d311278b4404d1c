"""PPO epochs (or encoder widths) against time to competence: the training SR of
PPO-from-scratch runs against the minutes of one core their env steps cost at each setting's
measured throughput.

    python tools/plot_epochs.py --out docs/figures/scratch_epochs.png \
        --run docs/figures/scratch_s0.csv 4 240.9 --run docs/figures/scratch_s1.csv 4 240.9 \
        --run docs/figures/scratch_s2.csv 4 240.9 --run docs/figures/scratch_ep10_s0.csv 10 116.2

Each ``--run LOG SETTING STEPS_PER_S`` is a trainer's ``progress.csv``, its setting (a number
is its ``ppo.n_epochs``; any other word, e.g. ``8/16/16``, is a label such as the encoder
widths) and the env steps/s of ``drlth bench train`` at that setting (docs/TRAINING.md). The
left panel is against env steps, the right against ``steps / STEPS_PER_S`` minutes: the
compute that a core needs for them, without the validation episodes and whatever else shared
the machine. Lines are the rolling training SR, dots the validation SR (deterministic), both
of the first curriculum stage (a promoted run's stage-2 rows are left out).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--run", nargs=3, action="append", required=True, metavar=("LOG", "SETTING", "SPS")
    )
    p.add_argument("--out", required=True, help="PNG to write")
    a = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    cycle = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange"]
    colours: dict[str, str] = {}
    for log, setting, sps in a.run:
        rows = [r for r in csv.DictReader(open(log)) if r.get("global_step")]
        rows = [r for r in rows if r.get("stage", "0") in ("0", "")]  # stage 1 (Task 1) only
        steps = [float(r["global_step"]) for r in rows]
        sr = [float(r["rolling_sr"]) for r in rows]
        name = f"{setting} epochs" if setting.isdigit() else setting
        label = f"{name} ({Path(log).stem})"
        c = colours.setdefault(setting, cycle[len(colours) % len(cycle)])
        ax_s.plot([s / 1e3 for s in steps], sr, color=c, alpha=0.8, label=label)
        ax_t.plot([s / float(sps) / 60 for s in steps], sr, color=c, alpha=0.8, label=label)
        val = [
            (s, float(r["val_sr"]))
            for s, r in zip(steps, rows)
            if r.get("val_sr") not in ("", "nan", None)
        ]
        if val:
            ax_s.plot([s / 1e3 for s, _ in val], [v for _, v in val], "o", color=c, ms=4)
            ax_t.plot(
                [s / float(sps) / 60 for s, _ in val], [v for _, v in val], "o", color=c, ms=4
            )
    ax_s.set_xlabel("env steps [thousands]")
    ax_t.set_xlabel("minutes of one core at the measured env steps/s")
    ax_s.set_ylabel("SR: rolling training (line), validation (dots)")
    for ax in (ax_s, ax_t):
        ax.grid(alpha=0.3)
    ax_t.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
