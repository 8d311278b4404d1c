"""Learned perception (torch): raw sensors -> the FPV and BEV traversability masks.

DRL-TH (Sec. III-C) makes its FPV mask from RGB with ERFNet, distilled from a SegFormer
teacher, and its BEV map from LiDAR points with CADNet. This package holds the networks:

* :mod:`.erfnet` - ERFNet (Romera et al. 2018), the FPV student, 84x84 padded to 88x88;
* :mod:`.segformer` - the SegFormer (MiT-b0) teacher, ``transformers`` (the ``perception``
  extra), built from a config; a user's weights load from a local folder only;
* :mod:`.distill` - cross-entropy on labelled pixels + T^2 KL(teacher || student);
* :mod:`.bevnet` - our CADNet stand-in: per-point MLP, scatter-max onto the BEV grid, U-Net;
* :mod:`.export` - ONNX export; :mod:`.checkpoint` - safetensors + JSON checkpoints;
* :mod:`.data` - Cityscapes- and SemanticKITTI-format folders (torch-free);
* :mod:`.train` - the training loops and the evaluation (mIoU); :mod:`.metrics` - mIoU.

The names below are imported on first use (PEP 562), so that ``drlth.perception.data`` can be
used without torch.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> the module that defines it.
_EXPORTS = {
    "BevNet": "bevnet",
    "BevNetConfig": "bevnet",
    "pad_point_clouds": "bevnet",
    "DistillConfig": "distill",
    "DistillLoss": "distill",
    "distillation_loss": "distill",
    "ERFNet": "erfnet",
    "ERFNetConfig": "erfnet",
    "count_parameters": "erfnet",
    "MissingExtraError": "segformer",
    "SegformerTeacher": "segformer",
    "SegformerTeacherConfig": "segformer",
    "load_local_segformer": "segformer",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"drlth.perception.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'drlth.perception' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
