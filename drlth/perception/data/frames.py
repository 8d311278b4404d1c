"""The frames a raw-sensor renderer hands to the writers (the seam of ``drlth data export``).

The renderer of ``drlth.sim`` (torch-free, below this package) yields plain arrays; the export
wraps them in these dataclasses and passes them to
:class:`~drlth.perception.data.cityscapes.CityscapesWriter` and
:class:`~drlth.perception.data.semantickitti.SemanticKittiWriter`. Labels are in the ids of
the file formats (Cityscapes ``labelIds``, SemanticKITTI semantic ids), so a rendered frame
and a real one are read back by the same loader and the same class table
(:mod:`.classes`); :data:`~drlth.perception.data.classes.SIM_CLASSES` gives the ids of each
thing the renderer draws, and :func:`encode_classes` turns a per-pixel (or per-point) class
index image into them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drlth.errors import SensorDataError
from drlth.perception.data.classes import (
    CITYSCAPES_TRAVERSABLE_LUT,
    SEMANTIC_KITTI_LUT,
    SIM_CLASSES,
)


@dataclass(frozen=True)
class CameraFrame:
    """One RGB image and its pixel labels.

    :param rgb: uint8 ``[H, W, 3]``.
    :param label: uint8 ``[H, W]`` Cityscapes labelIds (:data:`~.classes.CITYSCAPES_CLASSES`).
    :param town: the map it was rendered in ("" unknown).
    :param weather: ``sunny``, ``night``, ``fog``, ``rain`` or "" (unknown).
    """

    rgb: np.ndarray
    label: np.ndarray
    town: str = ""
    weather: str = ""

    def __post_init__(self) -> None:
        check_camera_frame(self.rgb, self.label)


@dataclass(frozen=True)
class LidarFrame:
    """One point cloud, its point labels and optionally the BEV target map.

    :param points: float32 ``[N, 4]``: x forward, y left, z up [m] in the sensor frame,
        intensity (remission) in [0, 1].
    :param labels: uint32 ``[N]`` SemanticKITTI labels: semantic id in the lower 16 bits,
        instance id in the upper 16.
    :param bev: uint8 ``[S, S]`` target map in the BEV layout of ``drlth.sim.sensors.bev``
        (1 free drivable, 0 not, 255 ignore), e.g. the simulator's geometric BEV map of the
        same state; None when the target is made from the labelled points.
    """

    points: np.ndarray
    labels: np.ndarray
    bev: np.ndarray | None = None
    town: str = ""
    weather: str = ""

    def __post_init__(self) -> None:
        check_lidar_frame(self.points, self.labels, self.bev)


def check_camera_frame(rgb: np.ndarray, label: np.ndarray, where: str = "camera frame") -> None:
    """Raise :class:`SensorDataError` unless ``rgb`` is uint8 [H, W, 3] and ``label`` uint8
    [H, W] of known Cityscapes labelIds."""
    if not (isinstance(rgb, np.ndarray) and rgb.dtype == np.uint8 and rgb.ndim == 3):
        raise SensorDataError(f"{where}: rgb must be uint8 [H, W, 3], got {_desc(rgb)}")
    if rgb.shape[2] != 3:
        raise SensorDataError(f"{where}: rgb must have 3 channels, got shape {rgb.shape}")
    if not (isinstance(label, np.ndarray) and label.dtype == np.uint8 and label.ndim == 2):
        raise SensorDataError(f"{where}: label must be uint8 [H, W], got {_desc(label)}")
    if label.shape != rgb.shape[:2]:
        raise SensorDataError(
            f"{where}: label is {label.shape[1]}x{label.shape[0]} but the image is "
            f"{rgb.shape[1]}x{rgb.shape[0]} (W x H)"
        )
    bad = CITYSCAPES_TRAVERSABLE_LUT[label] < 0
    if bad.any():
        raise SensorDataError(
            f"{where}: label holds ids outside the Cityscapes table: {sorted(set(label[bad]))[:8]}"
        )


def check_lidar_frame(
    points: np.ndarray, labels: np.ndarray, bev: np.ndarray | None, where: str = "lidar frame"
) -> None:
    """Raise :class:`SensorDataError` unless ``points`` is finite float32 [N, 4], ``labels``
    uint32 [N] of known SemanticKITTI ids and ``bev`` (if given) a square uint8 map."""
    if not (isinstance(points, np.ndarray) and points.dtype == np.float32 and points.ndim == 2):
        raise SensorDataError(f"{where}: points must be float32 [N, 4], got {_desc(points)}")
    if points.shape[1] != 4:
        raise SensorDataError(f"{where}: points must be [N, 4], got shape {points.shape}")
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        first = int(np.flatnonzero(~finite)[0])
        raise SensorDataError(
            f"{where}: {int((~finite).sum())} points hold NaN or Inf (first: point {first})"
        )
    if not (isinstance(labels, np.ndarray) and labels.dtype == np.uint32 and labels.ndim == 1):
        raise SensorDataError(f"{where}: labels must be uint32 [N], got {_desc(labels)}")
    if labels.shape[0] != points.shape[0]:
        raise SensorDataError(f"{where}: {labels.shape[0]} labels for {points.shape[0]} points")
    sem = labels & 0xFFFF
    bad = SEMANTIC_KITTI_LUT[sem] < 0
    if bad.any():
        raise SensorDataError(
            f"{where}: labels hold ids outside the SemanticKITTI table: {sorted(set(sem[bad]))[:8]}"
        )
    if bev is not None:
        if not (isinstance(bev, np.ndarray) and bev.dtype == np.uint8 and bev.ndim == 2):
            raise SensorDataError(f"{where}: bev must be uint8 [S, S], got {_desc(bev)}")
        if bev.shape[0] != bev.shape[1] or not np.isin(bev, (0, 1, 255)).all():
            raise SensorDataError(f"{where}: bev must be square with values 0, 1, 255")


def encode_classes(index: np.ndarray, names: Sequence[str], kind: str = "cityscapes") -> np.ndarray:
    """Per-pixel (or per-point) class indices -> the ids of an export format.

    :param index: int array of indices into ``names``.
    :param names: keys of :data:`~.classes.SIM_CLASSES` (e.g. the renderer's class list).
    :param kind: ``cityscapes`` (uint8 labelIds) or ``kitti`` (uint32 SemanticKITTI ids).
    :raises SensorDataError: an unknown name, an index out of range, or a class without
        LiDAR returns (``sky``) among the points.
    """
    unknown = [n for n in names if n not in SIM_CLASSES]
    if unknown:
        raise SensorDataError(f"unknown render classes {unknown}; known: {sorted(SIM_CLASSES)}")
    if kind == "cityscapes":
        table = np.array([SIM_CLASSES[n].cityscapes_id for n in names], np.int64)
        dtype = np.uint8
    elif kind == "kitti":
        table = np.array([SIM_CLASSES[n].kitti_id for n in names], np.int64)
        dtype = np.uint32
    else:
        raise SensorDataError(f"encode_classes: kind must be cityscapes or kitti, got {kind!r}")
    index = np.asarray(index)
    if index.size and (index.min() < 0 or index.max() >= len(names)):
        raise SensorDataError(f"class index out of range [0, {len(names)})")
    ids = table[index]
    if (ids < 0).any():
        raise SensorDataError("points of a class that gives no LiDAR return (e.g. sky)")
    return ids.astype(dtype)


def _desc(a: object) -> str:
    if isinstance(a, np.ndarray):
        return f"{a.dtype} {a.shape}"
    return type(a).__name__
