"""Teacher-student distillation loss for the FPV segmentation (DRL-TH Sec. III-C).

The student (ERFNet) learns from labelled pixels and from the teacher's (SegFormer's) soft
targets on every frame, labelled or not (Hinton et al., "Distilling the Knowledge in a
Neural Network", 2015). With student logits :math:`s`, teacher logits :math:`t`, temperature
:math:`T`, labels :math:`y` on the set :math:`\\mathcal{L}` of labelled pixels and :math:`\\Omega`
the pixels the teacher covers,

.. math::
   \\mathcal{L}_{CE} = -\\frac{1}{|\\mathcal{L}|} \\sum_{u \\in \\mathcal{L}}
       \\log \\operatorname{softmax}(s_u)_{y_u}, \\qquad
   \\mathcal{L}_{KD} = \\frac{T^2}{|\\Omega|} \\sum_{u \\in \\Omega} \\sum_c p^T_{u,c}
       \\big(\\log p^T_{u,c} - \\log q^T_{u,c}\\big),

with :math:`p^T = \\operatorname{softmax}(t / T)` and :math:`q^T = \\operatorname{softmax}(s / T)`,
i.e. :math:`T^2\\,\\mathrm{KL}(p^T \\,\\|\\, q^T)` averaged over pixels; the :math:`T^2` keeps the
soft-target gradients' scale independent of :math:`T`. The total is
``ce_weight * ce + kd_weight * kd``. A batch without a labelled pixel has ``ce = 0``.

A teacher with other classes than the student (19 Cityscapes classes vs. traversable / not)
is merged first: student class ``k`` gets the summed teacher probability of
``teacher_groups[k]`` (summed after the temperature, so :math:`p^T` stays a distribution).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import torch
import torch.nn.functional as F

from drlth.errors import ConfigError, SensorDataError

IGNORE_INDEX = 255


@dataclass(frozen=True)
class DistillConfig:
    """Weights and temperature of :func:`distillation_loss`."""

    temperature: float = 2.0
    """softmax temperature T of the soft targets"""
    ce_weight: float = 1.0
    """weight of the cross-entropy on labelled pixels"""
    kd_weight: float = 1.0
    """weight of T^2 KL(teacher || student)"""
    ignore_index: int = IGNORE_INDEX
    """label value of an unlabelled pixel"""

    def __post_init__(self) -> None:
        if not self.temperature > 0:
            raise ConfigError(f"distill.temperature must be > 0, got {self.temperature}")
        if self.ce_weight < 0 or self.kd_weight < 0:
            raise ConfigError("distill.ce_weight and kd_weight must be >= 0")


class DistillLoss(NamedTuple):
    """The loss and its two terms (scalars; ``total`` carries the gradient)."""

    total: torch.Tensor
    ce: torch.Tensor
    kd: torch.Tensor


def merge_classes(log_probs: torch.Tensor, groups: Sequence[Sequence[int]]) -> torch.Tensor:
    """Log-probabilities ``[B, C_t, Y, X]`` merged into ``[B, len(groups), Y, X]``: group ``k``
    gets ``log sum_{c in groups[k]} p_c``.

    :raises ConfigError: an empty group, an index out of range or used twice.
    """
    n = int(log_probs.shape[1])
    flat = [int(c) for g in groups for c in g]
    if any(len(g) == 0 for g in groups) or len(set(flat)) != len(flat):
        raise ConfigError(f"teacher_groups must be non-empty and disjoint, got {groups}")
    if any(not 0 <= c < n for c in flat):
        raise ConfigError(f"teacher_groups index out of range for {n} teacher classes: {groups}")
    merged = [torch.logsumexp(log_probs[:, list(g)], dim=1) for g in groups]  # each [B, Y, X]
    return torch.stack(merged, dim=1)  # [B, K, Y, X]


def cross_entropy_labelled(
    student_logits: torch.Tensor,
    labels: torch.Tensor,
    labelled: torch.Tensor | None = None,
    ignore_index: int = IGNORE_INDEX,
) -> torch.Tensor:
    """Mean cross-entropy over labelled pixels; 0 (with a gradient path) when there are none.

    :param student_logits: ``[B, C, Y, X]``.
    :param labels: ``[B, Y, X]`` int, ``ignore_index`` where unlabelled.
    :param labelled: ``[B]`` bool, False for a frame without labels (its pixels are ignored
        whatever ``labels`` holds there).
    """
    want = (int(student_logits.shape[0]), *(int(n) for n in student_logits.shape[2:]))
    if tuple(labels.shape) != want:
        raise SensorDataError(
            f"labels must have shape [B, H, W] = {want}, got {tuple(labels.shape)}"
        )
    labels = labels.long()
    if labelled is not None:
        labels = torch.where(labelled.view(-1, 1, 1), labels, torch.full_like(labels, ignore_index))
    valid = labels != ignore_index
    n_classes = int(student_logits.shape[1])
    bad = valid & ((labels < 0) | (labels >= n_classes))
    if bool(bad.any()):
        raise SensorDataError(
            f"labels hold values outside [0, {n_classes}) that are not ignore_index={ignore_index}"
        )
    n = valid.sum()
    if int(n) == 0:
        return student_logits.sum() * 0.0
    ce = F.cross_entropy(student_logits, labels, ignore_index=ignore_index, reduction="sum")
    return ce / n


def kd_kl(
    student_logits: torch.Tensor,
    teacher_logits: torch.Tensor,
    temperature: float,
    teacher_groups: Sequence[Sequence[int]] | None = None,
    mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """:math:`T^2\\,\\mathrm{KL}(p^T \\| q^T)` averaged over pixels (over ``mask`` [B, Y, X] when
    given). The teacher is detached; teacher logits at another size are resized bilinearly."""
    t = teacher_logits.detach()
    if t.shape[-2:] != student_logits.shape[-2:]:
        t = F.interpolate(t, size=student_logits.shape[-2:], mode="bilinear", align_corners=False)
    log_p = F.log_softmax(t / temperature, dim=1)  # [B, C_t, Y, X]
    if teacher_groups is not None:
        log_p = merge_classes(log_p, teacher_groups)  # [B, C, Y, X]
    if log_p.shape[1] != student_logits.shape[1]:
        raise ConfigError(
            f"teacher has {log_p.shape[1]} classes and the student {student_logits.shape[1]}: "
            "give teacher_groups to merge them"
        )
    log_q = F.log_softmax(student_logits / temperature, dim=1)
    kl = F.kl_div(log_q, log_p, reduction="none", log_target=True).sum(dim=1)  # [B, Y, X]
    if mask is None:
        kl = kl.mean()
    else:
        m = mask.to(kl.dtype)
        kl = (kl * m).sum() / m.sum().clamp_min(1.0)
    return kl * temperature**2


def distillation_loss(
    student_logits: torch.Tensor,
    labels: torch.Tensor | None,
    teacher_logits: torch.Tensor | None,
    cfg: DistillConfig | None = None,
    labelled: torch.Tensor | None = None,
    teacher_groups: Sequence[Sequence[int]] | None = None,
    kd_mask: torch.Tensor | None = None,
) -> DistillLoss:
    """``ce_weight * CE(labelled pixels) + kd_weight * T^2 KL(teacher_T || student_T)``.

    Shapes: ``student_logits [B, C, Y, X]``, ``labels [B, Y, X]`` (or None: no CE),
    ``teacher_logits [B, C_t, Y', X']`` (or None: no KD), ``labelled [B]`` bool,
    ``kd_mask [B, Y, X]`` bool.
    """
    cfg = cfg or DistillConfig()
    zero = student_logits.sum() * 0.0
    ce = (
        cross_entropy_labelled(student_logits, labels, labelled, cfg.ignore_index)
        if labels is not None
        else zero
    )
    kd = (
        kd_kl(student_logits, teacher_logits, cfg.temperature, teacher_groups, kd_mask)
        if teacher_logits is not None
        else zero
    )
    return DistillLoss(cfg.ce_weight * ce + cfg.kd_weight * kd, ce.detach(), kd.detach())
