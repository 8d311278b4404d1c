"""Run logs: progress.csv (one row per update) and TensorBoard scalars.

The one-command recipe (:mod:`drlth.rl.recipe`) names its phase in a ``phase`` column; its
own events (BC epochs, DAgger rounds, validations) go to ``recipe.csv`` (:data:`RECIPE_COLUMNS`)
and to TensorBoard under the tag ``<phase>/<column>``.
"""

from __future__ import annotations

import csv
import math
import warnings
from pathlib import Path

from drlth.rl.vecinfo import REWARD_TERMS

#: Columns of progress.csv, in order.
COLUMNS = (
    "phase",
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

#: Columns of the recipe's recipe.csv: one row per BC epoch, DAgger epoch, validation and phase.
RECIPE_COLUMNS = (
    "phase",
    "event",
    "round",
    "epoch",
    "update",
    "global_step",
    "samples",
    "episodes",
    "success_rate",
    "action_mse",
    "value_mse",
    "val_sr",
    "seconds",
    "wall_s",
)


class RunLogger:
    """Appends rows to ``run_dir/progress.csv`` and scalars to ``run_dir/tb``.

    :param run_dir: the run's directory.
    :param csv_enabled: write progress.csv.
    :param tensorboard: write TensorBoard events (warns and skips if unavailable).
    :param phase: written into every row's ``phase`` column (the recipe's phase; else empty).
    :param filename: the CSV file's name; ``columns`` its columns.
    :param tag: TensorBoard tag prefix (None: each row's ``phase``).
    :param step_key: the row's key of the TensorBoard step.
    """

    def __init__(
        self,
        run_dir: Path,
        csv_enabled: bool = True,
        tensorboard: bool = True,
        phase: str | None = None,
        *,
        filename: str = "progress.csv",
        columns: tuple[str, ...] = COLUMNS,
        tag: str | None = "train",
        step_key: str = "global_step",
    ) -> None:
        self.path = Path(run_dir) / filename
        self.columns = columns
        self.phase = phase
        self.tag = tag
        self.step_key = step_key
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
            w = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                if int(r["update"]) <= update:
                    w.writerow(r)

    def log(self, row: dict) -> None:
        """Write one update's row (missing columns are left empty)."""
        if self.phase is not None:
            row = {**row, "phase": self.phase}
        if self.csv_enabled:
            new = not self.path.is_file()
            with open(self.path, "a", newline="") as f:
                w = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
                if new:
                    w.writeheader()
                w.writerow(row)
        if self.writer is not None:
            step = int(row[self.step_key])
            tag = self.tag or row.get("phase") or "train"
            for k, v in row.items():
                if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                    if k not in ("update", "global_step", self.step_key):
                        self.writer.add_scalar(f"{tag}/{k}", v, step)
            self.writer.flush()

    def close(self) -> None:
        """Close the TensorBoard writer."""
        if self.writer is not None:
            self.writer.close()
