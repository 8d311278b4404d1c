"""Evaluation of the perception networks: mIoU of traversable vs not, overall and per tag.

``drlth perception eval`` and the trainers' validation both call :func:`evaluate_images`
(ERFNet, SegFormer on a Cityscapes-format folder) or :func:`evaluate_points` (the BEV network
on a SemanticKITTI-format folder). A prediction is the arg-max class (a teacher with more
classes, e.g. the 19 of Cityscapes, is merged into traversable / not first, with the groups of
the distillation); the BEV network's cell is traversable when its logit is > 0. The figures
are :mod:`drlth.perception.metrics`' and are reported for all frames and per ``weather`` and
per ``town`` tag (``drlth_meta.csv``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch
from torch import nn
from tqdm.auto import tqdm

from drlth.errors import ConfigError
from drlth.perception.datasets import ImageSet, PointSet, point_set
from drlth.perception.distill import merge_classes
from drlth.perception.metrics import GroupedConfusion


def predict_mask(
    logits: torch.Tensor, groups: Sequence[Sequence[int]] | None = None
) -> torch.Tensor:
    """uint8 ``[B, Y, X]`` traversable mask of class logits ``[B, C, Y, X]``: the arg-max, of
    the classes merged by ``groups`` (group 1 traversable) when given."""
    if groups is not None:
        logits = merge_classes(torch.log_softmax(logits, dim=1), groups)  # [B, 2, Y, X]
    return logits.argmax(dim=1).to(torch.uint8)


def _batches(n: int, size: int):
    for start in range(0, n, size):
        yield list(range(start, min(n, start + size)))


def evaluate_images(
    model: nn.Module,
    images: ImageSet,
    batch_size: int = 16,
    groups: Sequence[Sequence[int]] | None = None,
    progress: bool = False,
) -> dict:
    """mIoU of ``model`` (an image segmenter) on ``images``; see :meth:`GroupedConfusion.result`."""
    was = model.training
    model.eval()
    acc = GroupedConfusion(2)
    n = len(images)
    with torch.no_grad():
        for idx in tqdm(list(_batches(n, batch_size)), desc="eval", disable=not progress):
            image, labels = images.batch(idx)
            pred = predict_mask(model(image), groups).numpy()
            acc.add_batch(pred, labels.numpy(), [images.tags(i) for i in idx])
    model.train(was)
    return acc.result()


def evaluate_points(
    model: nn.Module, scans: PointSet, batch_size: int = 8, progress: bool = False
) -> dict:
    """mIoU of a BEV network on ``scans``; see :meth:`GroupedConfusion.result`."""
    was = model.training
    model.eval()
    acc = GroupedConfusion(2)
    with torch.no_grad():
        for idx in tqdm(list(_batches(len(scans), batch_size)), desc="eval", disable=not progress):
            points, mask, target = scans.batch(idx)
            pred = (model(points, mask)[:, 0] > 0).to(torch.uint8).numpy()  # [B, S, S]
            acc.add_batch(pred, target.numpy(), [scans.tags(i) for i in idx])
    model.train(was)
    return acc.result()


def teacher_groups(num_labels: int, groups: Sequence[Sequence[int]] | None = None):
    """The class groups that merge a teacher's ``num_labels`` classes into traversable / not:
    ``groups`` when given, None (identity) for 2 classes, the Cityscapes table for 19.

    :raises ConfigError: other class counts without ``groups``.
    """
    from drlth.perception.data.classes import CITYSCAPES_TRAIN_CLASSES, CITYSCAPES_TRAINID_GROUPS

    if groups is not None:
        return tuple(tuple(g) for g in groups)
    if num_labels == 2:
        return None
    if num_labels == CITYSCAPES_TRAIN_CLASSES:
        return CITYSCAPES_TRAINID_GROUPS
    raise ConfigError(
        f"a teacher with {num_labels} classes needs teacher_groups (which of its classes are "
        "not traversable, which are)"
    )


def evaluate_checkpoint(
    path: str | Path,
    root: str | Path,
    split: str = "val",
    cities: Sequence[str] = (),
    sequences: Sequence[str] = (),
    target: str | None = None,
    empty_cells: str | None = None,
    offset: Sequence[float] | None = None,
    crop: str = "none",
    batch_size: int = 16,
    progress: bool = False,
) -> dict:
    """mIoU of the perception checkpoint (or run) ``path`` on the folder ``root``: a
    Cityscapes-format folder (``split``, ``cities``) for ERFNet and SegFormer, a
    SemanticKITTI-format one (``sequences``) for the BEV network.

    The image size is the one the network was trained at; the BEV target (``target``,
    ``empty_cells``) and the point ``offset`` default to the training run's.
    """
    from drlth.checkpoint import checkpoint_dir, load_checkpoint
    from drlth.config import load_dataclass
    from drlth.perception.checkpoint import load_network
    from drlth.perception.data.cityscapes import scan_cityscapes
    from drlth.perception.trainconfig import ImageData, PointData

    d = checkpoint_dir(path)
    model = load_network(d)
    state = load_checkpoint(d).state
    name = state["network"]
    out: dict = {"network": name, "checkpoint": str(d), "data": str(root)}
    if name in ("erfnet", "segformer"):
        size = state.get("image_size")
        if size is None and name == "erfnet":
            size = (model.cfg.image_height, model.cfg.image_width)
        if size is None:
            raise ConfigError(f"checkpoint {d} does not record the image size it was trained at")
        data = ImageData(root=str(root), split=split, cities=tuple(cities), crop=crop, cache=False)
        images = ImageSet(scan_cityscapes(root, split, cities), tuple(size), data)
        groups = teacher_groups(model.cfg.num_labels) if name == "segformer" else None
        out.update(image_size=list(size), split=split)
        out.update(evaluate_images(model, images, batch_size, groups, progress))
        return out
    trained = (state.get("train_config") or {}).get("data") or {}
    data = load_dataclass(
        PointData,
        {
            "root": str(root),
            "sequences": list(sequences),
            "target": target or state.get("target", "points"),
            "empty_cells": empty_cells or state.get("empty_cells", "ignore"),
            "offset": list(offset) if offset is not None else trained.get("offset", [0, 0, 0]),
            "cache": False,
        },
        "eval data",
    )
    out.update(target=data.target, empty_cells=data.empty_cells, offset=list(data.offset))
    out.update(evaluate_points(model, point_set(data, model.cfg, 0), batch_size, progress))
    return out
