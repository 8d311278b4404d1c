"""Run logs of the perception trainers: ``progress.csv`` (one row per epoch) and TensorBoard.

The same two outputs as the RL trainer's :class:`drlth.rl.logger.RunLogger` (tags
``<tag>/<column>``); it is not reused because ``drlth.rl`` is above ``drlth.perception`` in
the package layering (docs/ARCHITECTURE.md, "Layers").
"""

from __future__ import annotations

import csv
import math
import warnings
from pathlib import Path

#: Columns of progress.csv, in order.
COLUMNS = (
    "epoch",
    "step",
    "loss",
    "ce",
    "kd",
    "lr",
    "val_miou",
    "val_iou_traversable",
    "samples",
    "samples_per_s",
    "seconds",
)


class EpochLogger:
    """Appends rows to ``run_dir/progress.csv`` and scalars to ``run_dir/tb``.

    :param tag: TensorBoard tag prefix (``teacher``, ``student``, ``bev``).
    :param tensorboard: write TensorBoard events (warns and skips when unavailable).
    """

    def __init__(self, run_dir: str | Path, tag: str, tensorboard: bool = True) -> None:
        self.path = Path(run_dir) / "progress.csv"
        self.tag = tag
        self.writer = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self.writer = SummaryWriter(str(Path(run_dir) / "tb"))
            except ImportError as exc:
                warnings.warn(f"TensorBoard logging is off ({exc})", stacklevel=2)

    def truncate_after(self, epoch: int) -> None:
        """On resume: drop the rows of epochs after ``epoch`` (written after its checkpoint)."""
        if not self.path.is_file():
            return
        with open(self.path, newline="") as f:
            rows = [r for r in csv.DictReader(f) if int(r["epoch"]) <= epoch]
        with open(self.path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)

    def log(self, row: dict) -> None:
        """Write one epoch's row (missing columns are left empty)."""
        new = not self.path.is_file()
        with open(self.path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow(row)
        if self.writer is not None:
            for k, v in row.items():
                if k in ("epoch", "step") or isinstance(v, bool):
                    continue
                if isinstance(v, (int, float)) and math.isfinite(v):
                    self.writer.add_scalar(f"{self.tag}/{k}", v, int(row["step"]))
            self.writer.flush()

    def close(self) -> None:
        """Close the TensorBoard writer."""
        if self.writer is not None:
            self.writer.close()
