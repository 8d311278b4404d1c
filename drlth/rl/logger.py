"""Run logs: progress.csv (one row per update) and TensorBoard scalars."""

from __future__ import annotations

import csv
import math
import warnings
from pathlib import Path

from drlth.rl.vecinfo import REWARD_TERMS

#: Columns of progress.csv, in order.
COLUMNS = (
    "update",
    "global_step",
    "stage",
    "env_id",
    "episodes",
    "return_mean",
    "length_mean",
    "sr",
    "rolling_sr",
    "val_sr",
    "sr_task1",
    *(f"{k}_mean" for k in REWARD_TERMS),
    "policy_loss",
    "value_loss",
    "entropy",
    "approx_kl",
    "clip_fraction",
    "std_v",
    "std_w",
    "loss",
    "grad_norm",
    "explained_variance",
    "gradient_steps",
    "kl_stopped",
    "steps_per_s",
    "return_scale",
    "critic_warmup",
    "imitation_coef",
    "imitation_loss",
)


class RunLogger:
    """Appends rows to ``run_dir/progress.csv`` and scalars to ``run_dir/tb``.

    :param run_dir: the run's directory.
    :param csv_enabled: write progress.csv.
    :param tensorboard: write TensorBoard events (warns and skips if unavailable).
    """

    def __init__(self, run_dir: Path, csv_enabled: bool = True, tensorboard: bool = True) -> None:
        self.path = Path(run_dir) / "progress.csv"
        self.csv_enabled = csv_enabled
        self.writer = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self.writer = SummaryWriter(str(Path(run_dir) / "tb"))
            except ImportError as exc:
                warnings.warn(f"TensorBoard logging is off ({exc})", stacklevel=2)

    def truncate_after(self, update: int) -> None:
        """On resume: drop rows of updates after ``update`` (written after the checkpoint)."""
        if not self.path.is_file():
            return
        with open(self.path, newline="") as f:
            rows = list(csv.DictReader(f))
        with open(self.path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            w.writeheader()
            for r in rows:
                if int(r["update"]) <= update:
                    w.writerow(r)

    def log(self, row: dict) -> None:
        """Write one update's row (missing columns are left empty)."""
        if self.csv_enabled:
            new = not self.path.is_file()
            with open(self.path, "a", newline="") as f:
                w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
                if new:
                    w.writeheader()
                w.writerow(row)
        if self.writer is not None:
            step = int(row["global_step"])
            for k, v in row.items():
                if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                    if k not in ("update", "global_step"):
                        self.writer.add_scalar(f"train/{k}", v, step)
            self.writer.flush()

    def close(self) -> None:
        """Close the TensorBoard writer."""
        if self.writer is not None:
            self.writer.close()
