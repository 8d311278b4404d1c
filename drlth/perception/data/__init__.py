"""Perception data in and out: Cityscapes- and SemanticKITTI-format folders (numpy and PIL only).

* :mod:`.classes` - the class tables (Cityscapes labelIds -> traversable, SemanticKITTI ids
  -> drivable / other ground / obstacle) and the ids of what the renderer draws;
* :mod:`.cityscapes` - images with label images: scan, read, resize, write;
* :mod:`.semantickitti` - ``.bin`` scans with ``.label`` files (and drlth's ``bev/*.png``
  targets): scan, read, write;
* :mod:`.bevtarget` - the 64x64 BEV target from labelled points;
* :mod:`.frames` - :class:`CameraFrame` and :class:`LidarFrame`, what a renderer hands to the
  writers; :mod:`.meta` - the per-frame town and weather tags (``drlth_meta.csv``).

This package does not import torch; the training datasets are in :mod:`drlth.perception.train`.
"""

from drlth.perception.data.bevtarget import rasterise_points
from drlth.perception.data.cityscapes import (
    CityscapesWriter,
    ImageSample,
    load_pair,
    map_labels,
    read_label_ids,
    read_rgb,
    scan_cityscapes,
)
from drlth.perception.data.classes import (
    CITYSCAPES_CLASSES,
    CITYSCAPES_TRAINID_GROUPS,
    IGNORE,
    SEMANTIC_KITTI_CLASSES,
    SIM_CLASSES,
    PointClass,
)
from drlth.perception.data.frames import CameraFrame, LidarFrame, encode_classes
from drlth.perception.data.semantickitti import (
    PointSample,
    SemanticKittiWriter,
    load_scan,
    point_classes,
    read_bev,
    read_labels,
    read_points,
    scan_semantic_kitti,
)

__all__ = [
    "CITYSCAPES_CLASSES",
    "CITYSCAPES_TRAINID_GROUPS",
    "IGNORE",
    "SEMANTIC_KITTI_CLASSES",
    "SIM_CLASSES",
    "CameraFrame",
    "CityscapesWriter",
    "ImageSample",
    "LidarFrame",
    "PointClass",
    "PointSample",
    "SemanticKittiWriter",
    "encode_classes",
    "load_pair",
    "load_scan",
    "map_labels",
    "point_classes",
    "rasterise_points",
    "read_bev",
    "read_label_ids",
    "read_labels",
    "read_points",
    "read_rgb",
    "scan_cityscapes",
    "scan_semantic_kitti",
]
