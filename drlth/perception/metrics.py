"""Segmentation metrics: confusion matrix, per-class IoU, mIoU (numpy).

For ``K`` classes, the confusion matrix :math:`M_{ab}` counts pixels (or BEV cells) of
target class ``a`` predicted as ``b``, over pixels whose target is not ``ignore``. Then

.. math::
   \\mathrm{IoU}_k = \\frac{M_{kk}}{\\sum_b M_{kb} + \\sum_a M_{ak} - M_{kk}}, \\qquad
   \\mathrm{mIoU} = \\frac{1}{|\\mathcal{K}|} \\sum_{k \\in \\mathcal{K}} \\mathrm{IoU}_k,

with :math:`\\mathcal{K}` the classes whose union (the denominator) is not empty: a class that
is absent from both the targets and the predictions has no IoU (NaN) and is left out of the
mean, as in the Cityscapes evaluation. Here ``K = 2``: not traversable (0) and traversable (1).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from drlth.errors import SensorDataError


def confusion_matrix(
    pred: np.ndarray, target: np.ndarray, num_classes: int = 2, ignore: int = 255
) -> np.ndarray:
    """int64 ``[K, K]`` counts (rows: target, columns: prediction) over non-ignored pixels.

    :raises SensorDataError: shapes differ, or a kept value lies outside ``[0, K)``.
    """
    pred, target = np.asarray(pred), np.asarray(target)
    if pred.shape != target.shape:
        raise SensorDataError(f"prediction {pred.shape} and target {target.shape} differ in shape")
    keep = target != ignore
    t, p = target[keep].astype(np.int64), pred[keep].astype(np.int64)
    if t.size and (t.min() < 0 or t.max() >= num_classes or p.min() < 0 or p.max() >= num_classes):
        raise SensorDataError(f"class values outside [0, {num_classes}) (ignore {ignore})")
    return np.bincount(t * num_classes + p, minlength=num_classes**2).reshape(
        num_classes, num_classes
    )


def iou_per_class(conf: np.ndarray) -> np.ndarray:
    """float64 ``[K]`` IoU of each class; NaN where its union is empty."""
    conf = np.asarray(conf, np.float64)
    tp = np.diag(conf)
    union = conf.sum(axis=0) + conf.sum(axis=1) - tp
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, tp / union, np.nan)


def mean_iou(conf: np.ndarray) -> float:
    """Mean of :func:`iou_per_class` over the classes that have one (NaN if none has)."""
    iou = iou_per_class(conf)
    return float(np.nanmean(iou)) if np.isfinite(iou).any() else float("nan")


def summary(conf: np.ndarray) -> dict:
    """JSON-ready figures of a confusion matrix: ``miou``, ``iou`` (per class, None where
    undefined), ``accuracy`` and ``pixels`` (counted, ignored ones left out)."""
    iou = iou_per_class(conf)
    n = int(conf.sum())
    acc = float(np.trace(conf) / n) if n else float("nan")
    return {
        "miou": _num(mean_iou(conf)),
        "iou": [_num(v) for v in iou],
        "accuracy": _num(acc),
        "pixels": n,
    }


def _num(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


class GroupedConfusion:
    """Confusion matrices of all frames and of each group (weather, town) of frames."""

    def __init__(self, num_classes: int = 2, ignore: int = 255) -> None:
        self.k, self.ignore = num_classes, ignore
        self.total = np.zeros((num_classes, num_classes), np.int64)
        self.groups: dict[str, dict[str, np.ndarray]] = {}
        self.frames = 0

    def add(self, pred: np.ndarray, target: np.ndarray, tags: dict[str, str] | None = None) -> None:
        """Add one frame (``pred``, ``target`` of one shape) with its ``tags`` (e.g.
        ``{"weather": "fog", "town": "Town02"}``; an empty tag counts as ``untagged``)."""
        c = confusion_matrix(pred, target, self.k, self.ignore)
        self.total += c
        self.frames += 1
        for name, value in (tags or {}).items():
            by = self.groups.setdefault(name, {})
            key = value or "untagged"
            by[key] = by.get(key, np.zeros_like(self.total)) + c

    def add_batch(self, pred: np.ndarray, target: np.ndarray, tags: Iterable[dict[str, str]]):
        """:meth:`add` for each frame of ``pred``, ``target`` [B, ...]."""
        for p, t, g in zip(pred, target, tags):
            self.add(p, t, g)

    def result(self) -> dict:
        """``{"frames", "miou", "iou", "accuracy", "pixels", "per_<tag>": {value: {...}}}``."""
        out = {"frames": self.frames, **summary(self.total)}
        for name, by in self.groups.items():
            out[f"per_{name}"] = {k: summary(v) for k, v in sorted(by.items())}
        return out
