"""mIoU against a slow, obvious reference; undefined classes; per-tag groups."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drlth.errors import SensorDataError
from drlth.perception.metrics import GroupedConfusion, confusion_matrix, iou_per_class, mean_iou


def _slow_miou(pred, target, k, ignore=255):
    """IoU_c = |pred = c and target = c| / |pred = c or target = c| over non-ignored pixels,
    counted pixel by pixel; the mean over classes whose union is not empty."""
    ious = []
    for c in range(k):
        inter = union = 0
        for p, t in zip(pred.ravel().tolist(), target.ravel().tolist()):
            if t == ignore:
                continue
            inter += p == c and t == c
            union += p == c or t == c
        if union:
            ious.append(inter / union)
    return sum(ious) / len(ious)


@pytest.mark.parametrize("k", [2, 3])
def test_miou_against_the_slow_reference(k):
    rng = np.random.default_rng(k)
    pred = rng.integers(0, k, (3, 17, 13))
    target = rng.integers(0, k, (3, 17, 13))
    target[rng.random(target.shape) < 0.2] = 255
    conf = confusion_matrix(pred, target, k)
    assert conf.sum() == (target != 255).sum()
    assert mean_iou(conf) == pytest.approx(_slow_miou(pred, target, k), abs=1e-12)


def test_hand_built_and_undefined_classes():
    target = np.array([[0, 0, 1, 1], [1, 1, 255, 255]])
    pred = np.array([[0, 1, 1, 1], [0, 1, 0, 1]])
    # class 0: inter 1, union 3 (pred 0 at (0,0), (1,0); target 0 at (0,0), (0,1))
    # class 1: inter 3, union 5
    np.testing.assert_allclose(iou_per_class(confusion_matrix(pred, target)), [1 / 3, 3 / 5])
    only_ones = confusion_matrix(np.ones((2, 2), int), np.ones((2, 2), int))
    iou = iou_per_class(only_ones)
    assert math.isnan(iou[0]) and iou[1] == 1.0 and mean_iou(only_ones) == 1.0
    with pytest.raises(SensorDataError, match="differ in shape"):
        confusion_matrix(pred[:1], target)
    with pytest.raises(SensorDataError, match="outside"):
        confusion_matrix(pred * 2, target)


def test_grouped_by_weather():
    acc = GroupedConfusion()
    t = np.array([[0, 1], [1, 1]])
    acc.add(t, t, {"weather": "sunny"})
    acc.add(1 - t, t, {"weather": "fog"})
    acc.add(t, t, {"weather": ""})
    r = acc.result()
    assert r["frames"] == 3 and r["pixels"] == 12
    assert r["per_weather"]["sunny"]["miou"] == 1.0 and r["per_weather"]["fog"]["miou"] == 0.0
    assert r["per_weather"]["untagged"]["miou"] == 1.0
    # all frames: the IoU of the summed matrix, not the mean of the frames' IoUs
    conf = confusion_matrix(np.stack([t, 1 - t, t]), np.stack([t, t, t]))
    assert r["miou"] == pytest.approx(mean_iou(conf))
