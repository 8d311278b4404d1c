"""Learned perception (torch): raw sensors -> the FPV and BEV traversability masks.

DRL-TH (Sec. III-C) makes its FPV mask from RGB with ERFNet, distilled from a SegFormer
teacher, and its BEV map from LiDAR points with CADNet. This package holds the networks:

* :mod:`.erfnet` - ERFNet (Romera et al. 2018), the FPV student, 84x84 padded to 88x88;
* :mod:`.segformer` - the SegFormer (MiT-b0) teacher, ``transformers`` (the ``perception``
  extra), built from a config; a user's weights load from a local folder only;
* :mod:`.distill` - cross-entropy on labelled pixels + T^2 KL(teacher || student);
* :mod:`.bevnet` - our CADNet stand-in: per-point MLP, scatter-max onto the BEV grid, U-Net;
* :mod:`.export` - ONNX export; :mod:`.checkpoint` - safetensors + JSON checkpoints.

Nothing here is trained yet, and nothing is wired into the env or the CLI (docs/PERCEPTION.md).
"""

from drlth.perception.bevnet import BevNet, BevNetConfig, pad_point_clouds
from drlth.perception.distill import DistillConfig, DistillLoss, distillation_loss
from drlth.perception.erfnet import ERFNet, ERFNetConfig, count_parameters
from drlth.perception.segformer import (
    MissingExtraError,
    SegformerTeacher,
    SegformerTeacherConfig,
    load_local_segformer,
)

__all__ = [
    "BevNet",
    "BevNetConfig",
    "DistillConfig",
    "DistillLoss",
    "ERFNet",
    "ERFNetConfig",
    "MissingExtraError",
    "SegformerTeacher",
    "SegformerTeacherConfig",
    "count_parameters",
    "distillation_loss",
    "load_local_segformer",
    "pad_point_clouds",
]
