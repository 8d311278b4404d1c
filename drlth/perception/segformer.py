"""The SegFormer teacher: ``transformers``' ``SegformerForSemanticSegmentation`` (MiT-b0).

DRL-TH (Sec. III-C) distils ERFNet from a SegFormer (Xie et al., NeurIPS 2021) pretrained on
Cityscapes. Here the teacher is built from a config, never downloaded: the default is MiT-b0
(Xie et al., Table 6: hidden sizes 32/64/160/256, depths 2/2/2/2, heads 1/2/5/8, reduction
ratios 8/4/2/1, overlapping patch embeddings 7/3/3/3 with strides 4/2/2/2, MLP ratio 4, an
all-MLP decoder of width 256), 3,714,658 parameters for 2 classes (the paper's 3.7 M).

A user who holds real weights (e.g. a Cityscapes checkpoint saved with ``save_pretrained``)
loads them by local path with :func:`load_local_segformer`; a hub name is refused.

``transformers`` is the ``perception`` extra (``pip install 'drlth[perception]'``) and is
imported only when a teacher is built: ERFNet, the BEV network and the losses do not need it.

Like :class:`drlth.perception.erfnet.ERFNet`, the teacher takes RGB in [0, 1] and normalises
it itself (ImageNet mean and std, as SegFormer's image processor does); its logits, which
SegFormer makes at 1/4 of the input size, are upsampled bilinearly to the input size.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from drlth.errors import CheckpointError, ConfigError, DrlthError
from drlth.perception.erfnet import IMAGENET_MEAN, IMAGENET_STD, check_image

#: The ``transformers`` release the ``perception`` extra pins.
TRANSFORMERS_PIN = "transformers==5.27.1"

# "org/name" or "org/name@rev": the shape of a model-hub id (checked only for paths that do
# not exist, to give the clearer message).
_HUB_ID = re.compile(r"^[A-Za-z0-9][\w.-]*/[\w.-]+(@[\w.-]+)?$")


class MissingExtraError(DrlthError, ImportError):
    """An optional dependency (a pip extra of drlth) is not installed."""


def import_transformers() -> Any:
    """The ``transformers`` module, or :class:`MissingExtraError` naming the extra."""
    try:
        import transformers
    except ImportError as exc:
        raise MissingExtraError(
            "the SegFormer teacher needs the 'perception' extra (transformers): "
            f"pip install 'drlth[perception]' (or {TRANSFORMERS_PIN}); import failed: {exc}"
        ) from None
    return transformers


@dataclass(frozen=True)
class SegformerTeacherConfig:
    """SegFormer hyper-parameters (defaults: MiT-b0 with its all-MLP decoder)."""

    num_labels: int = 2
    """output classes (2: non-traversable 0, traversable 1; 19 for Cityscapes weights)"""
    num_channels: int = 3
    """input channels (RGB)"""
    hidden_sizes: tuple[int, ...] = (32, 64, 160, 256)
    """channels of the four encoder stages"""
    depths: tuple[int, ...] = (2, 2, 2, 2)
    """transformer blocks per stage"""
    num_attention_heads: tuple[int, ...] = (1, 2, 5, 8)
    """attention heads per stage"""
    sr_ratios: tuple[int, ...] = (8, 4, 2, 1)
    """spatial-reduction ratios of the efficient self-attention, per stage"""
    patch_sizes: tuple[int, ...] = (7, 3, 3, 3)
    """overlapping patch-embedding kernel per stage"""
    strides: tuple[int, ...] = (4, 2, 2, 2)
    """patch-embedding stride per stage"""
    mlp_ratios: tuple[int, ...] = (4, 4, 4, 4)
    """Mix-FFN expansion per stage"""
    decoder_hidden_size: int = 256
    """width of the all-MLP decoder"""
    drop_path_rate: float = 0.1
    """stochastic depth at the last block (training only)"""
    classifier_dropout_prob: float = 0.1
    """dropout before the classifier (training only)"""
    input_mean: tuple[float, ...] = IMAGENET_MEAN
    """per-channel mean subtracted from the [0, 1] input"""
    input_std: tuple[float, ...] = IMAGENET_STD
    """per-channel std the centred input is divided by"""

    def __post_init__(self) -> None:
        if self.num_labels < 1 or self.num_channels < 1:
            raise ConfigError("segformer.num_labels and num_channels must be >= 1")
        per_stage = (
            "hidden_sizes",
            "depths",
            "num_attention_heads",
            "sr_ratios",
            "patch_sizes",
            "strides",
            "mlp_ratios",
        )
        lengths = {name: len(getattr(self, name)) for name in per_stage}
        if len(set(lengths.values())) != 1:
            raise ConfigError(f"segformer: per-stage lists differ in length: {lengths}")
        for h, n in zip(self.hidden_sizes, self.num_attention_heads):
            if h % n:
                raise ConfigError(f"segformer: hidden size {h} is not divisible by {n} heads")
        if len(self.input_mean) != self.num_channels or len(self.input_std) != self.num_channels:
            raise ConfigError("segformer.input_mean and input_std need one value per channel")

    def hf_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``transformers.SegformerConfig``."""
        skip = {"input_mean", "input_std"}
        kw = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}
        kw = {k: list(v) if isinstance(v, tuple) else v for k, v in kw.items()}
        kw["num_encoder_blocks"] = len(self.depths)
        return kw

    @classmethod
    def from_hf(cls, hf_config: Any) -> SegformerTeacherConfig:
        """The config of a loaded ``transformers`` model (e.g. a user's Cityscapes b5)."""
        kw: dict[str, Any] = {}
        for f in fields(cls):
            if f.name in ("input_mean", "input_std"):
                continue
            v = getattr(hf_config, f.name)
            kw[f.name] = tuple(v) if isinstance(v, list) else v
        return cls(**kw)


class SegformerTeacher(nn.Module):
    """SegFormer on RGB in [0, 1], logits at the input size.

    Shapes: ``image [B, 3, Y, X]`` -> ``logits [B, num_labels, Y, X]``.

    :param cfg: the architecture; the weights are random (built from the config).
    :param model: an already built ``SegformerForSemanticSegmentation`` to wrap instead
        (:func:`load_local_segformer`); ``cfg`` must then describe it.
    """

    def __init__(self, cfg: SegformerTeacherConfig | None = None, model: nn.Module | None = None):
        super().__init__()
        self.cfg = cfg or SegformerTeacherConfig()
        if model is None:
            tf = import_transformers()
            model = tf.SegformerForSemanticSegmentation(tf.SegformerConfig(**self.cfg.hf_kwargs()))
        self.model = model
        c = self.cfg.num_channels
        self.register_buffer("mean", torch.tensor(self.cfg.input_mean).view(1, c, 1, 1))
        self.register_buffer("std", torch.tensor(self.cfg.input_std).view(1, c, 1, 1))

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        if not torch.jit.is_tracing():
            check_image(image, self.cfg.num_channels)
        x = (image - self.mean) / self.std
        logits = self.model(pixel_values=x).logits  # [B, L, Y/4, X/4]
        return F.interpolate(logits, size=image.shape[-2:], mode="bilinear", align_corners=False)


def load_local_segformer(path: str | Path, **cfg_overrides: Any) -> SegformerTeacher:
    """A teacher with a user's own SegFormer weights from a local ``save_pretrained`` folder.

    The folder needs ``config.json`` and ``model.safetensors`` (or sharded safetensors):
    ``transformers`` is called with ``local_files_only=True`` and ``use_safetensors=True``,
    so nothing is downloaded and nothing is unpickled.

    :param cfg_overrides: fields of :class:`SegformerTeacherConfig` the folder cannot tell
        (``input_mean``, ``input_std``).
    :raises CheckpointError: ``path`` is a hub name, not a directory, or holds no safetensors
        weights.
    :raises MissingExtraError: ``transformers`` is not installed.
    """
    text = str(path)
    p = Path(path).expanduser()
    if not p.is_dir():
        if _HUB_ID.match(text) and not p.exists():
            raise CheckpointError(
                f"{text!r} looks like a model-hub name: drlth never downloads weights. Fetch "
                "them yourself and pass the local directory (config.json + *.safetensors)"
            )
        raise CheckpointError(f"SegFormer weights: {text!r} is not a local directory")
    if not (p / "config.json").is_file():
        raise CheckpointError(f"SegFormer weights: {p} has no config.json")
    if not any(p.glob("*.safetensors")):
        raise CheckpointError(
            f"SegFormer weights: {p} has no *.safetensors file (pickled .bin weights are not "
            "loaded: convert them to safetensors)"
        )
    tf = import_transformers()
    try:
        model = tf.SegformerForSemanticSegmentation.from_pretrained(
            str(p), local_files_only=True, use_safetensors=True
        )
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"SegFormer weights in {p} cannot be loaded: {exc}") from None
    try:
        cfg = SegformerTeacherConfig.from_hf(model.config)
        if cfg_overrides:
            cfg = SegformerTeacherConfig(**{**cfg.__dict__, **cfg_overrides})
    except (TypeError, AttributeError, ConfigError) as exc:
        raise CheckpointError(f"SegFormer weights in {p}: unusable config ({exc})") from None
    return SegformerTeacher(cfg, model=model).eval()
