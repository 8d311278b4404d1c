"""Distillation loss against slow by-hand references and torch's kl_div semantics."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from drlth.errors import ConfigError, SensorDataError
from drlth.perception.distill import (
    DistillConfig,
    cross_entropy_labelled,
    distillation_loss,
    kd_kl,
)


def _softmax(row, temp):
    e = [math.exp(v / temp) for v in row]
    s = sum(e)
    return [v / s for v in e]


def _slow_kd(student, teacher, temp, groups=None):
    """T^2 * mean over pixels of sum_c p (log p - log q), one pixel at a time."""
    s, t = student.tolist(), teacher.tolist()
    b, c, h, w = student.shape
    ct = teacher.shape[1]
    total, n = 0.0, 0
    for bi in range(b):
        for y in range(h):
            for x in range(w):
                q = _softmax([s[bi][k][y][x] for k in range(c)], temp)
                p = _softmax([t[bi][k][y][x] for k in range(ct)], temp)
                if groups is not None:
                    p = [sum(p[k] for k in g) for g in groups]
                total += sum(pk * (math.log(pk) - math.log(qk)) for pk, qk in zip(p, q))
                n += 1
    return temp**2 * total / n


def _slow_ce(student, labels, labelled, ignore):
    s, lab = student.tolist(), labels.tolist()
    b, c, h, w = student.shape
    total, n = 0.0, 0
    for bi in range(b):
        if not labelled[bi]:
            continue
        for y in range(h):
            for x in range(w):
                k = lab[bi][y][x]
                if k == ignore:
                    continue
                row = [s[bi][j][y][x] for j in range(c)]
                total += -math.log(_softmax(row, 1.0)[k])
                n += 1
    return total / n


def test_kd_matches_a_by_hand_reference():
    student = torch.randn(2, 3, 4, 5, dtype=torch.float64) * 2
    teacher = torch.randn(2, 3, 4, 5, dtype=torch.float64) * 3
    for temp in (1.0, 2.0, 4.0):
        got = kd_kl(student, teacher, temp)
        assert got.item() == pytest.approx(_slow_kd(student, teacher, temp), rel=1e-10)


def test_kd_matches_kl_div_batchmean_over_pixels():
    student = torch.randn(3, 2, 6, 7)
    teacher = torch.randn(3, 2, 6, 7)
    temp = 3.0
    flat = lambda z: z.permute(0, 2, 3, 1).reshape(-1, z.shape[1])  # [B*Y*X, C]
    ref = (
        F.kl_div(
            F.log_softmax(flat(student) / temp, dim=1),
            F.softmax(flat(teacher) / temp, dim=1),
            reduction="batchmean",
        )
        * temp**2
    )
    torch.testing.assert_close(kd_kl(student, teacher, temp), ref)


def test_kd_gradient_is_hintons_closed_form():
    """d(T^2 KL)/ds = T (q - p) / N per pixel (Hinton et al. 2015, Sec. 2.1)."""
    student = torch.randn(1, 3, 2, 2, dtype=torch.float64, requires_grad=True)
    teacher = torch.randn(1, 3, 2, 2, dtype=torch.float64)
    temp = 2.5
    kd_kl(student, teacher, temp).backward()
    q = F.softmax(student.detach() / temp, dim=1)
    p = F.softmax(teacher / temp, dim=1)
    torch.testing.assert_close(student.grad, temp * (q - p) / 4)
    assert kd_kl(teacher, teacher, temp).abs().item() < 1e-12


def test_ce_on_labelled_pixels_only():
    student = torch.randn(2, 3, 4, 4, dtype=torch.float64)
    labels = torch.randint(0, 3, (2, 4, 4))
    labels[0, 0, :2] = 255
    labels[1, 2, 3] = 7  # an unlabelled frame may hold anything
    labelled = torch.tensor([True, False])
    got = cross_entropy_labelled(student, labels, labelled)
    assert got.item() == pytest.approx(_slow_ce(student, labels, [True, False], 255), rel=1e-10)


def test_total_is_weighted_sum_and_no_labels_gives_zero_ce():
    student = torch.randn(2, 2, 5, 5, requires_grad=True)
    teacher = torch.randn(2, 2, 5, 5)
    labels = torch.randint(0, 2, (2, 5, 5))
    cfg = DistillConfig(temperature=2.0, ce_weight=0.7, kd_weight=0.3)
    out = distillation_loss(student, labels, teacher, cfg)
    ce = F.cross_entropy(student, labels)
    kd = kd_kl(student, teacher, 2.0)
    torch.testing.assert_close(out.total, 0.7 * ce + 0.3 * kd)
    torch.testing.assert_close(out.ce, ce.detach())
    none = distillation_loss(student, labels, teacher, cfg, labelled=torch.tensor([False, False]))
    assert none.ce.item() == 0.0
    torch.testing.assert_close(none.total, 0.3 * kd)
    none.total.backward()
    assert torch.isfinite(student.grad).all() and student.grad.abs().sum() > 0


def test_teacher_classes_merged_into_student_classes():
    student = torch.randn(1, 2, 3, 3, dtype=torch.float64)
    teacher = torch.randn(1, 5, 3, 3, dtype=torch.float64)
    groups = [[0, 2, 4], [1, 3]]
    got = kd_kl(student, teacher, 2.0, teacher_groups=groups)
    assert got.item() == pytest.approx(_slow_kd(student, teacher, 2.0, groups), rel=1e-10)
    with pytest.raises(ConfigError, match="teacher_groups"):
        kd_kl(student, teacher, 2.0, teacher_groups=[[0, 1], [1, 2]])
    with pytest.raises(ConfigError, match="5 classes"):
        kd_kl(student, teacher, 2.0)


def test_teacher_at_higher_resolution_is_resized():
    student = torch.randn(1, 2, 4, 4)
    teacher = torch.randn(1, 2, 8, 8)
    small = F.interpolate(teacher, size=(4, 4), mode="bilinear", align_corners=False)
    torch.testing.assert_close(kd_kl(student, teacher, 1.5), kd_kl(student, small, 1.5))


def test_bad_labels_are_a_clear_error():
    student = torch.randn(1, 2, 3, 3)
    with pytest.raises(SensorDataError, match="outside"):
        cross_entropy_labelled(student, torch.full((1, 3, 3), 2))
    with pytest.raises(SensorDataError, match="shape"):
        cross_entropy_labelled(student, torch.zeros(1, 4, 3, dtype=torch.long))
    with pytest.raises(ConfigError, match="temperature"):
        DistillConfig(temperature=0.0)
