"""ERFNet, the FPV student: RGB image -> traversable / non-traversable logits.

Written from the architecture description of Romera et al., "ERFNet: Efficient Residual
Factorized ConvNet for Real-time Semantic Segmentation" (IEEE T-ITS 19(1), 2018), Table I
and Sec. III (not from the reference code, which is CC BY-NC). DRL-TH (Sec. III-C) runs it on
84x84 camera crops to make the FPV mask.

Layers (Table I of the ERFNet paper; ``C`` = classes; resolutions for an 88x88 input)::

    1       downsampler 3 -> 16            44x44
    2       downsampler 16 -> 64           22x22
    3-7     5 x non-bottleneck-1D 64       22x22
    8       downsampler 64 -> 128          11x11
    9-16    8 x non-bottleneck-1D 128, dilations 2, 4, 8, 16, 2, 4, 8, 16
    17      upsampler 128 -> 64            22x22
    18-19   2 x non-bottleneck-1D 64
    20      upsampler 64 -> 16             44x44
    21-22   2 x non-bottleneck-1D 16
    23      transposed conv 16 -> C        88x88

* **Downsampler** (after ENet): the concatenation of a 3x3 stride-2 convolution with
  ``out - in`` filters and a 2x2 max-pool of the input (``in`` channels), then BN and ReLU.
* **Non-bottleneck-1D** (Fig. 2c): a residual block of two factorised 3x3 convolutions,
  each split into 3x1 then 1x3; the second pair is dilated. With ``x`` the input,

  .. math::
     y = \\mathrm{ReLU}\\big(x + \\mathrm{Drop}(\\mathrm{BN}(W^{1\\times3}_{d}
         \\mathrm{ReLU}(W^{3\\times1}_{d}\\,\\mathrm{ReLU}(\\mathrm{BN}(W^{1\\times3}
         \\mathrm{ReLU}(W^{3\\times1} x)))))))\\big)

* **Upsampler**: a 3x3 stride-2 transposed convolution, BN, ReLU; the last layer is a 2x2
  stride-2 transposed convolution straight to the class logits.

Decisions (the paper leaves them open or states them only in passing):

* every convolution has a bias; BN has ``eps = 1e-3``;
* dropout is channel-wise (``Dropout2d``) at 0.03 in the 64-channel encoder blocks and 0.3 in
  the 128-channel ones, none in the decoder (the values Romera et al. train with);
* the input is RGB in ``[0, 1]``; the network normalises it with a fixed per-channel mean and
  std (ImageNet's by default) so that the zero padding below is the mean colour;
* three stride-2 stages need a side that is a multiple of 8: an 84x84 input is zero-padded
  symmetrically to 88x88 (2 pixels each side; the odd pixel, when there is one, goes
  bottom/right) and the logits are cropped back by the same offsets, so output pixel (i, j)
  is input pixel (i, j) (:func:`pad_offsets`).

Parameters: 2,063,086 for 2 classes, the paper's "2.06 M": 2,056,494 convolution weights and
biases plus 6,592 BN scales and shifts (BN's running statistics are buffers, not counted).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from drlth.errors import ConfigError, SensorDataError

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
BN_EPS = 1e-3
#: Dilations of the eight 128-channel non-bottleneck-1D blocks (ERFNet Table I, layers 9-16).
ENCODER_DILATIONS = (2, 4, 8, 16, 2, 4, 8, 16)


@dataclass(frozen=True)
class ERFNetConfig:
    """ERFNet hyper-parameters (defaults: the paper's network, DRL-TH's 84x84 FPV)."""

    num_classes: int = 2
    """output classes (2: non-traversable 0, traversable 1)"""
    in_channels: int = 3
    """input channels (RGB)"""
    dropout_64: float = 0.03
    """channel dropout of the five 64-channel encoder blocks"""
    dropout_128: float = 0.3
    """channel dropout of the eight 128-channel encoder blocks"""
    image_height: int = 84
    """expected input rows (DRL-TH's FPV); any size is accepted, padded to a multiple of 8"""
    image_width: int = 84
    """expected input columns"""
    input_mean: tuple[float, ...] = IMAGENET_MEAN
    """per-channel mean subtracted from the [0, 1] input"""
    input_std: tuple[float, ...] = IMAGENET_STD
    """per-channel std the centred input is divided by"""

    def __post_init__(self) -> None:
        if self.num_classes < 1 or self.in_channels < 1:
            raise ConfigError("erfnet.num_classes and erfnet.in_channels must be >= 1")
        for name in ("dropout_64", "dropout_128"):
            p = getattr(self, name)
            if not 0.0 <= p < 1.0:
                raise ConfigError(f"erfnet.{name} must lie in [0, 1), got {p}")
        if len(self.input_mean) != self.in_channels or len(self.input_std) != self.in_channels:
            raise ConfigError("erfnet.input_mean and input_std need one value per input channel")
        if any(s <= 0 for s in self.input_std):
            raise ConfigError(f"erfnet.input_std must be positive, got {self.input_std}")
        if self.image_height < 1 or self.image_width < 1:
            raise ConfigError("erfnet.image_height and image_width must be >= 1")


class DownsamplerBlock(nn.Module):
    """Concat(3x3 stride-2 conv [out - in filters], 2x2 max-pool) -> BN -> ReLU.

    Shapes: ``[B, C_in, Y, X] -> [B, C_out, Y/2, X/2]`` (Y, X even).
    """

    def __init__(self, in_channels: int, out_channels: int) -> None:
        super().__init__()
        if out_channels <= in_channels:
            raise ConfigError("a downsampler must widen: out_channels > in_channels")
        self.conv = nn.Conv2d(in_channels, out_channels - in_channels, 3, stride=2, padding=1)
        self.pool = nn.MaxPool2d(2, stride=2)
        self.bn = nn.BatchNorm2d(out_channels, eps=BN_EPS)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.bn(torch.cat([self.conv(x), self.pool(x)], dim=1)))


class NonBottleneck1D(nn.Module):
    """Residual block of two factorised (3x1, 1x3) convolution pairs, the second dilated.

    Shapes: ``[B, C, Y, X] -> [B, C, Y, X]``.
    """

    def __init__(self, channels: int, dilation: int = 1, dropout: float = 0.0) -> None:
        super().__init__()
        c, d = channels, dilation
        self.conv3x1_1 = nn.Conv2d(c, c, (3, 1), padding=(1, 0))
        self.conv1x3_1 = nn.Conv2d(c, c, (1, 3), padding=(0, 1))
        self.bn1 = nn.BatchNorm2d(c, eps=BN_EPS)
        self.conv3x1_2 = nn.Conv2d(c, c, (3, 1), padding=(d, 0), dilation=(d, 1))
        self.conv1x3_2 = nn.Conv2d(c, c, (1, 3), padding=(0, d), dilation=(1, d))
        self.bn2 = nn.BatchNorm2d(c, eps=BN_EPS)
        self.dropout = nn.Dropout2d(dropout) if dropout > 0 else nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.conv3x1_1(x))
        y = F.relu(self.bn1(self.conv1x3_1(y)))
        y = F.relu(self.conv3x1_2(y))
        y = self.dropout(self.bn2(self.conv1x3_2(y)))
        return F.relu(x + y)


class UpsamplerBlock(nn.Module):
    """3x3 stride-2 transposed conv -> BN -> ReLU. Shapes: ``[B, C_in, Y, X] -> [B, C_out,
    2Y, 2X]``."""

    def __init__(self, in_channels: int, out_channels: int) -> None:
        super().__init__()
        self.conv = nn.ConvTranspose2d(
            in_channels, out_channels, 3, stride=2, padding=1, output_padding=1
        )
        self.bn = nn.BatchNorm2d(out_channels, eps=BN_EPS)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.bn(self.conv(x)))


class ERFNetEncoder(nn.Module):
    """Layers 1-16. Shapes: ``[B, C_in, Y, X] -> [B, 128, Y/8, X/8]``."""

    def __init__(self, cfg: ERFNetConfig) -> None:
        super().__init__()
        layers: list[nn.Module] = [
            DownsamplerBlock(cfg.in_channels, 16),
            DownsamplerBlock(16, 64),
        ]
        layers += [NonBottleneck1D(64, 1, cfg.dropout_64) for _ in range(5)]
        layers.append(DownsamplerBlock(64, 128))
        layers += [NonBottleneck1D(128, d, cfg.dropout_128) for d in ENCODER_DILATIONS]
        self.layers = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)


class ERFNetDecoder(nn.Module):
    """Layers 17-23. Shapes: ``[B, 128, Y/8, X/8] -> [B, C, Y, X]`` (logits)."""

    def __init__(self, cfg: ERFNetConfig) -> None:
        super().__init__()
        self.layers = nn.Sequential(
            UpsamplerBlock(128, 64),
            NonBottleneck1D(64),
            NonBottleneck1D(64),
            UpsamplerBlock(64, 16),
            NonBottleneck1D(16),
            NonBottleneck1D(16),
        )
        self.output = nn.ConvTranspose2d(16, cfg.num_classes, 2, stride=2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.output(self.layers(x))


def pad_offsets(height: int, width: int, multiple: int = 8) -> tuple[int, int, int, int]:
    """Zero padding ``(top, bottom, left, right)`` that brings ``height`` x ``width`` to the
    next multiple of ``multiple``, split evenly (the odd pixel bottom/right).

    84x84 -> ``(2, 2, 2, 2)``: 88x88.
    """
    ph = -height % multiple
    pw = -width % multiple
    return ph // 2, ph - ph // 2, pw // 2, pw - pw // 2


def pad_to_multiple(x: torch.Tensor, multiple: int = 8) -> tuple[torch.Tensor, tuple[int, ...]]:
    """``x`` [B, C, Y, X] zero-padded by :func:`pad_offsets`; returns it and the offsets."""
    offsets = pad_offsets(int(x.shape[-2]), int(x.shape[-1]), multiple)
    top, bottom, left, right = offsets
    if not any(offsets):
        return x, offsets
    return F.pad(x, (left, right, top, bottom)), offsets


def crop_padding(y: torch.Tensor, offsets: tuple[int, ...]) -> torch.Tensor:
    """Undo :func:`pad_to_multiple` on ``y`` [B, C, Y', X'] (same spatial size as the padded
    input)."""
    top, bottom, left, right = offsets
    return y[..., top : y.shape[-2] - bottom, left : y.shape[-1] - right]


class PadCrop(nn.Module):
    """Run ``core`` on the input zero-padded to a multiple of ``multiple``; crop its output.

    ``core`` must map ``[B, C, Y, X]`` to ``[B, C', Y, X]`` (same spatial size).
    """

    def __init__(self, core: nn.Module, multiple: int = 8) -> None:
        super().__init__()
        self.core = core
        self.multiple = multiple

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        xp, offsets = pad_to_multiple(x, self.multiple)
        return crop_padding(self.core(xp), offsets)


class ERFNetCore(nn.Module):
    """Encoder + decoder on a side that is a multiple of 8 (no normalisation, no padding)."""

    def __init__(self, cfg: ERFNetConfig) -> None:
        super().__init__()
        self.encoder = ERFNetEncoder(cfg)
        self.decoder = ERFNetDecoder(cfg)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decoder(self.encoder(x))


class ERFNet(nn.Module):
    """ERFNet on RGB in [0, 1]: normalise, pad to a multiple of 8, segment, crop.

    Shapes: ``image [B, 3, Y, X]`` (float, [0, 1]) -> ``logits [B, C, Y, X]``.
    """

    def __init__(self, cfg: ERFNetConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg or ERFNetConfig()
        self.net = PadCrop(ERFNetCore(self.cfg), multiple=8)
        c = self.cfg.in_channels
        self.register_buffer("mean", torch.tensor(self.cfg.input_mean).view(1, c, 1, 1))
        self.register_buffer("std", torch.tensor(self.cfg.input_std).view(1, c, 1, 1))

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        if not torch.jit.is_tracing() and not torch.compiler.is_compiling():
            check_image(image, self.cfg.in_channels)
        return self.net((image - self.mean) / self.std)  # [B, C, Y, X]


def check_image(image: torch.Tensor, channels: int, name: str = "image") -> None:
    """Raise :class:`SensorDataError` unless ``image`` is a finite float [B, channels, Y, X]."""
    if image.dim() != 4 or image.shape[1] != channels:
        raise SensorDataError(
            f"{name} must have shape [B, {channels}, H, W], got {tuple(image.shape)}"
        )
    if not image.is_floating_point():
        raise SensorDataError(
            f"{name} must be a float tensor in [0, 1], got {image.dtype} (divide uint8 by 255)"
        )
    if not bool(torch.isfinite(image).all()):
        raise SensorDataError(f"{name} holds NaN or Inf values")


def count_parameters(model: nn.Module) -> int:
    """Trainable parameters of ``model`` (BN running statistics are buffers: not counted)."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
