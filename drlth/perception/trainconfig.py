"""Configs of ``drlth perception train-teacher | train-student | train-bev`` (strict YAML).

Each command reads one YAML mapping into one of :class:`TeacherTrainConfig`,
:class:`StudentTrainConfig`, :class:`BevTrainConfig` with :func:`drlth.config.load_dataclass`
(an unknown key is an error); the resolved config is saved as ``RUN/config.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from drlth.errors import ConfigError
from drlth.perception.bevnet import BevNetConfig
from drlth.perception.distill import DistillConfig
from drlth.perception.erfnet import ERFNetConfig
from drlth.perception.segformer import SegformerTeacherConfig


@dataclass(frozen=True)
class ImageData:
    """A Cityscapes-format folder (:mod:`drlth.perception.data.cityscapes`)."""

    root: str
    """dataset root (holds leftImg8bit/ and gtFine/)"""
    split: str = "train"
    """split folder (train, val, test, ...)"""
    cities: tuple[str, ...] = ()
    """cities (drlth's export: towns) to use; empty: all"""
    crop: Literal["none", "center"] = "none"
    """before resizing: none (stretch) or a centre crop to the network's aspect ratio"""
    cache: bool = True
    """keep the resized frames in memory after the first epoch"""


@dataclass(frozen=True)
class PointData:
    """A SemanticKITTI-format folder (:mod:`drlth.perception.data.semantickitti`)."""

    root: str
    """dataset root (holds sequences/)"""
    sequences: tuple[str, ...] = ()
    """sequences to use (e.g. ["00", "01"]); empty: all"""
    target: Literal["points", "maps"] = "points"
    """BEV target: rasterised from the labelled points, or the bev/*.png maps"""
    empty_cells: Literal["ignore", "negative"] = "ignore"
    """target of a cell without labelled points (target: points): left out, or 0"""
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """added to every point's x, y, z [m]: sensor frame -> the BEV grid's frame"""
    max_points: int = 0
    """keep at most this many points (inside the grid) per scan, a seeded draw; 0: all"""
    cache: bool = True
    """keep the cropped scans and targets in memory after the first epoch"""

    def __post_init__(self) -> None:
        if self.max_points < 0:
            raise ConfigError(f"max_points must be >= 0, got {self.max_points}")


@dataclass(frozen=True)
class OptimConfig:
    """AdamW with a per-step learning-rate schedule."""

    epochs: int = 20
    """passes over the training frames"""
    batch_size: int = 8
    """frames per gradient step"""
    lr: float = 5e-4
    """peak learning rate"""
    weight_decay: float = 1e-4
    """AdamW's decoupled weight decay"""
    schedule: Literal["constant", "poly"] = "poly"
    """poly: lr (1 - step / steps)^0.9 (ERFNet's and SegFormer's)"""
    grad_clip: float = 0.0
    """clip the gradient norm to this (0: off)"""

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 1:
            raise ConfigError("optim.epochs and optim.batch_size must be >= 1")
        if not self.lr > 0 or self.weight_decay < 0 or self.grad_clip < 0:
            raise ConfigError("optim.lr must be > 0; weight_decay and grad_clip >= 0")


@dataclass(frozen=True)
class RunLogConfig:
    """Progress, logs and checkpoints."""

    progress: bool = True
    """tqdm progress bars"""
    tensorboard: bool = True
    """TensorBoard events in RUN/tb"""
    checkpoint_every: int = 1
    """epochs between checkpoints (the last epoch always writes one)"""
    keep: int = 2
    """checkpoints kept (older ones are deleted)"""

    def __post_init__(self) -> None:
        if self.checkpoint_every < 1 or self.keep < 1:
            raise ConfigError("log.checkpoint_every and log.keep must be >= 1")


def _size(name: str, size: tuple[int, int]) -> None:
    if len(size) != 2 or min(size) < 8:
        raise ConfigError(f"{name} must be [height, width], each >= 8, got {list(size)}")


@dataclass(frozen=True)
class TeacherTrainConfig:
    """``drlth perception train-teacher``: SegFormer on image / label pairs."""

    data: ImageData
    """training frames"""
    val: ImageData | None = None
    """validation frames (mIoU after each epoch)"""
    network: SegformerTeacherConfig = field(default_factory=SegformerTeacherConfig)
    """the architecture (MiT-b0 by default); ignored with init"""
    init: str | None = None
    """start from a user's SegFormer weights: a local save_pretrained folder (never a hub name)"""
    image_size: tuple[int, int] = (256, 256)
    """[height, width] the teacher sees (higher than the student's 84x84)"""
    labels: Literal["traversable", "cityscapes"] = "traversable"
    """train on traversable / not (2 classes) or on the 19 Cityscapes trainIds"""
    hflip: bool = True
    """mirror a frame left-right with probability 1/2 (a seeded draw)"""
    optim: OptimConfig = field(default_factory=lambda: OptimConfig(lr=2e-4))
    seed: int = 0
    """seed of the weights, the frame order and the augmentation"""
    log: RunLogConfig = field(default_factory=RunLogConfig)

    def __post_init__(self) -> None:
        _size("image_size", self.image_size)
        want = 19 if self.labels == "cityscapes" else 2
        if self.init is None and self.network.num_labels != want:
            raise ConfigError(f"labels: {self.labels} needs network.num_labels = {want}")


@dataclass(frozen=True)
class StudentTrainConfig:
    """``drlth perception train-student``: ERFNet from labels and (optionally) a teacher."""

    data: ImageData
    """training frames"""
    val: ImageData | None = None
    """validation frames (mIoU after each epoch)"""
    network: ERFNetConfig = field(default_factory=ERFNetConfig)
    """the student (its image_height x image_width is the input size, 84x84)"""
    teacher: str | None = None
    """a teacher: a perception checkpoint or run of train-teacher, or a local SegFormer
    save_pretrained folder; None: labels only"""
    teacher_image_size: tuple[int, int] | None = None
    """[height, width] the teacher sees; None: the size its checkpoint was trained at"""
    teacher_groups: tuple[tuple[int, ...], ...] | None = None
    """teacher classes merged into each student class; None: identity for 2 classes, the
    Cityscapes table for 19"""
    label_fraction: float = 1.0
    """share of the training frames whose labels are used (a seeded draw); without a teacher
    the student trains on those frames only, with one it is distilled on all"""
    distill: DistillConfig = field(default_factory=DistillConfig)
    hflip: bool = True
    """mirror a frame left-right with probability 1/2 (a seeded draw)"""
    optim: OptimConfig = field(default_factory=OptimConfig)
    seed: int = 0
    """seed of the weights, the labelled frames, the frame order and the augmentation"""
    log: RunLogConfig = field(default_factory=RunLogConfig)

    def __post_init__(self) -> None:
        if not 0.0 <= self.label_fraction <= 1.0:
            raise ConfigError(f"label_fraction must lie in [0, 1], got {self.label_fraction}")
        if self.label_fraction == 0.0 and self.teacher is None:
            raise ConfigError("label_fraction 0 needs a teacher (nothing to learn from)")
        if self.teacher_image_size is not None:
            _size("teacher_image_size", self.teacher_image_size)
        if self.network.num_classes != 2:
            raise ConfigError("the student segments traversable / not: network.num_classes 2")


@dataclass(frozen=True)
class BevTrainConfig:
    """``drlth perception train-bev``: the BEV network on point clouds."""

    data: PointData
    """training scans"""
    val: PointData | None = None
    """validation scans (mIoU after each epoch)"""
    network: BevNetConfig = field(default_factory=BevNetConfig)
    """the BEV network (its grid is the simulator's 64x64 map)"""
    mirror: bool = True
    """mirror a scan left-right (y -> -y, target columns reversed) with probability 1/2"""
    walls: float = 0.0
    """probability, per scan and epoch, of raising the scan's other-ground returns
    (sidewalk, kerb, terrain) into wall returns, so that walls stand flush with the road
    (*decision*: 0, off; docs/PERCEPTION.md, "Why the BEV network fails off Town02"). The
    scans must carry point labels."""
    pos_weight: float = 1.0
    """weight of the traversable cells in the binary cross-entropy"""
    optim: OptimConfig = field(default_factory=lambda: OptimConfig(lr=1e-3))
    seed: int = 0
    """seed of the weights, the point draws, the scan order and the augmentation"""
    log: RunLogConfig = field(default_factory=RunLogConfig)

    def __post_init__(self) -> None:
        if self.network.point_features != 4:
            raise ConfigError(
                "SemanticKITTI scans have 4 features (x, y, z, remission): "
                f"network.point_features must be 4, got {self.network.point_features}"
            )
        if not self.pos_weight > 0:
            raise ConfigError(f"pos_weight must be > 0, got {self.pos_weight}")
        if not 0.0 <= self.walls <= 1.0:
            raise ConfigError(f"walls is a probability in [0, 1], got {self.walls}")


#: command kind -> its config class.
TRAIN_CONFIGS: dict[str, type] = {
    "teacher": TeacherTrainConfig,
    "student": StudentTrainConfig,
    "bev": BevTrainConfig,
}
