"""Training sets over the data folders: frames at a network's size, batched into tensors.

:class:`ImageSet` serves Cityscapes-format frames resized to one size; :class:`PointSet`
serves SemanticKITTI-format scans, cropped to the BEV grid, with their 64x64 targets. Both
read lazily, keep what they read when ``cache`` is on, and batch with an optional left-right
mirror per frame (the trainer draws it from its seeded generator).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from drlth.perception.bevnet import pad_point_clouds
from drlth.perception.data.bevtarget import (
    crop_to_grid,
    mirror_points,
    raise_other_ground,
    rasterise_points,
)
from drlth.perception.data.cityscapes import ImageSample, LabelSpace, load_pair
from drlth.perception.data.classes import IGNORE
from drlth.perception.data.semantickitti import (
    PointSample,
    load_scan,
    point_classes,
    read_bev,
    scan_semantic_kitti,
)
from drlth.perception.trainconfig import ImageData, PointData


class ImageSet:
    """Frames of ``samples`` at ``size`` = (height, width), labels in ``space``."""

    def __init__(
        self,
        samples: Sequence[ImageSample],
        size: tuple[int, int],
        data: ImageData,
        space: LabelSpace = "traversable",
    ) -> None:
        self.samples = list(samples)
        self.size = (int(size[0]), int(size[1]))
        self.crop = data.crop
        self.space = space
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] | None = {} if data.cache else None

    def __len__(self) -> int:
        return len(self.samples)

    def tags(self, i: int) -> dict[str, str]:
        """The frame's weather and town tags."""
        s = self.samples[i]
        return {"weather": s.weather, "town": s.town}

    def get(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(rgb uint8 [H, W, 3], labels uint8 [H, W])`` of frame ``i``."""
        if self._cache is not None and i in self._cache:
            return self._cache[i]
        item = load_pair(self.samples[i], self.size, self.crop, self.space)
        if self._cache is not None:
            self._cache[i] = item
        return item

    def batch(
        self, idx: Sequence[int], flip: np.ndarray | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``image float [B, 3, H, W]`` in [0, 1] and ``labels int64 [B, H, W]`` of frames
        ``idx``, each mirrored left-right where ``flip`` is True."""
        rgbs, labs = zip(*(self.get(int(i)) for i in idx))
        rgb = np.stack(rgbs)  # [B, H, W, 3]
        lab = np.stack(labs)  # [B, H, W]
        if flip is not None and flip.any():
            rgb[flip] = rgb[flip][:, :, ::-1]
            lab[flip] = lab[flip][:, :, ::-1]
        image = torch.from_numpy(rgb).permute(0, 3, 1, 2).float().div_(255.0)  # [B, 3, H, W]
        return image.contiguous(), torch.from_numpy(lab).long()


class PointSet:
    """Scans of ``samples`` cropped to the BEV grid, with their targets.

    :param seed: seed of the per-scan draw of ``data.max_points`` points and of the heights
        drawn by the ``walls`` augmentation (which needs samples with labels: each point's
        :class:`~.data.classes.PointClass` is kept when they have them).
    """

    def __init__(
        self,
        samples: Sequence[PointSample],
        data: PointData,
        grid_size: int,
        cell: float,
        seed: int = 0,
    ) -> None:
        self.samples = list(samples)
        self.data = data
        self.size, self.cell = grid_size, cell
        self.seed = seed
        self._cache: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray | None]] | None = (
            {} if data.cache else None
        )

    def __len__(self) -> int:
        return len(self.samples)

    def tags(self, i: int) -> dict[str, str]:
        """The scan's weather and town tags."""
        s = self.samples[i]
        return {"weather": s.weather, "town": s.town}

    def get(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(points float32 [P, 4], target uint8 [S, S])`` of scan ``i``."""
        pts, target, _ = self._item(i)
        return pts, target

    def classes_of(self, i: int) -> np.ndarray:
        """uint8 ``[P]`` classes of :meth:`get`'s points (samples with labels only)."""
        cls = self._item(i)[2]
        if cls is None:
            raise ValueError(f"scan {i} has no point labels: its classes are unknown")
        return cls

    def _item(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        if self._cache is not None and i in self._cache:
            return self._cache[i]
        s = self.samples[i]
        pts, lab = load_scan(s)
        pts = pts.copy()
        pts[:, :3] += np.asarray(self.data.offset, np.float32)
        cls = point_classes(lab, str(s.labels)) if lab is not None else None
        if self.data.target == "maps":
            target = read_bev(s.bev, self.size)
        else:
            empty = IGNORE if self.data.empty_cells == "ignore" else 0
            target = rasterise_points(pts, cls, self.size, self.cell, empty)
        keep = crop_to_grid(pts, self.size, self.cell)
        pts = pts[keep]
        cls = cls[keep] if cls is not None else None
        if 0 < self.data.max_points < len(pts):
            rng = np.random.default_rng([self.seed, i])
            pick = np.sort(rng.choice(len(pts), self.data.max_points, replace=False))
            pts = pts[pick]
            cls = cls[pick] if cls is not None else None
        item = (np.ascontiguousarray(pts), target, cls)
        if self._cache is not None:
            self._cache[i] = item
        return item

    def batch(
        self,
        idx: Sequence[int],
        flip: np.ndarray | None = None,
        walls: np.ndarray | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``points [B, P, 4]``, ``mask [B, P]`` and ``target uint8 [B, S, S]`` of scans
        ``idx``, each with its other-ground returns raised into walls where ``walls`` is True
        (:func:`~.data.bevtarget.raise_other_ground`; the same heights for a scan every
        time), then mirrored left-right where ``flip`` is True."""
        clouds, targets = [], []
        for k, i in enumerate(idx):
            pts, tgt = self.get(int(i))
            if walls is not None and walls[k]:
                rng = np.random.default_rng([self.seed, 1, int(i)])
                pts = raise_other_ground(pts, self.classes_of(int(i)), rng)
            if flip is not None and flip[k]:
                pts, tgt = mirror_points(pts), tgt[:, ::-1]
            clouds.append(torch.from_numpy(np.ascontiguousarray(pts)))
            targets.append(np.ascontiguousarray(tgt))
        points, mask = pad_point_clouds(clouds)
        return points, mask, torch.from_numpy(np.stack(targets))


def point_set(data: PointData, net_cfg, seed: int, classes: bool = False) -> PointSet:
    """The scans of ``data`` for a BEV network of ``net_cfg``'s grid, read with their point
    labels when the target is ``points`` or ``classes`` asks for them (the ``walls``
    augmentation needs the points' classes)."""
    samples = scan_semantic_kitti(
        data.root,
        data.sequences,
        labels=data.target == "points" or classes,
        bev=data.target == "maps",
    )
    return PointSet(samples, data, net_cfg.grid_size, net_cfg.cell, seed)
