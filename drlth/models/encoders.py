"""Per-frame CNN encoders: R-CNN on the FPV mask, L-CNN on the BEV map (paper Sec. III-B).

The paper uses "two CNNs with different architectures" and gives no layer sizes. The inputs
are binary masks (1 = traversable), so both networks are small: a mask carries little texture,
and what matters is the shape and position of free-space boundaries. The two differ because
their images differ:

- **FPV 84x84** (perspective camera image): near ground fills the lower rows and the road
  edges are long, mostly straight boundaries; a coarse first layer (8x8, stride 4) sees them
  well and keeps the cost low. Three layers: 84 -> 20 -> 9 -> 7.
- **BEV 64x64** (metric, robot-centred, about 0.47 m per cell): a pedestrian covers only 1-2
  cells, so a stride-4 first layer would smear it away. Smaller kernels with stride 2 keep
  single-cell obstacles visible and the spatial layout intact: 64 -> 32 -> 16 -> 8.

Masks are mapped from {0, 1} to {-1, +1} so that blocked cells are not silent zeros. The final
linear layer has no activation (*decision*): with ReLU features all pairwise cosines would be
non-negative and mostly large, and the TG-GAT edge threshold cos > 0.8 (Eq. 11) would then
connect almost every pair.

The convolutions run in the channels-last (NHWC) memory layout: oneDNN's kernels for these
few-channel layers are faster on it (forward + backward of a 256-sample training minibatch,
one thread, same process: 214 -> 190 ms in float32, 155 -> 124 ms with bfloat16 encoders;
acting latency is unchanged). The layout changes how values are stored, not what they are;
checkpoints store plain contiguous tensors.

Precision: by default everything runs in float32. :func:`set_encoder_precision` switches the
encoders of a network to bfloat16 autocast (convolutions and the final linear layer in
bfloat16, float32 output), a training-speed option for CPUs with native bfloat16 (AVX512-BF16
or AMX); the rest of the network stays in float32.
"""

from __future__ import annotations

import torch
from torch import nn

from drlth.errors import ConfigError

PRECISIONS = ("fp32", "bf16")


def mask_to_input(x: torch.Tensor) -> torch.Tensor:
    """Masks [N, Y, X] (uint8 {0,1} or float in [0, 1]) -> float [N, 1, Y, X] in [-1, 1]."""
    return x.to(torch.float32).unsqueeze(1) * 2.0 - 1.0


def bf16_native() -> bool:
    """Whether this CPU runs bfloat16 convolutions natively (otherwise they are emulated)."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):  # pragma: no cover - builds without oneDNN
        return False


def set_encoder_precision(model: nn.Module, precision: str) -> int:
    """Run every FPV / BEV encoder of ``model`` in ``precision`` ("fp32" or "bf16").

    :returns: the number of encoders switched.
    :raises ConfigError: on an unknown precision.
    """
    if precision not in PRECISIONS:
        raise ConfigError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    n = 0
    for m in model.modules():
        if isinstance(m, (FPVEncoder, BEVEncoder)):
            m.precision = precision
            n += 1
    return n


class _Encoder(nn.Module):
    """Shared forward of the two CNNs: channels-last convolutions, then the linear layer."""

    precision: str = "fp32"
    conv: nn.Sequential
    fc: nn.Linear

    def _features(self, mask: torch.Tensor) -> torch.Tensor:
        x = mask_to_input(mask).contiguous(memory_format=torch.channels_last)
        if self.precision == "bf16":
            with torch.autocast(x.device.type, dtype=torch.bfloat16):
                return self.fc(self.conv(x).flatten(1)).float()
        return self.fc(self.conv(x).flatten(1))  # flatten follows the logical NCHW order


def _channels_last(conv: nn.Sequential) -> nn.Sequential:
    """``conv`` with its weights in the channels-last layout (see the module docstring)."""
    return conv.to(memory_format=torch.channels_last)


class FPVEncoder(_Encoder):
    """R-CNN: FPV traversability mask [N, 84, 84] -> F_r [N, F].

    Shapes: input [N, 84, 84]; conv maps (default ``channels``) [N, 16, 20, 20] ->
    [N, 32, 9, 9] -> [N, 32, 7, 7]; output [N, F].
    """

    def __init__(self, feature_dim: int = 256, channels: tuple[int, int, int] = (16, 32, 32)):
        super().__init__()
        c1, c2, c3 = (int(c) for c in channels)
        self.conv = nn.Sequential(
            nn.Conv2d(1, c1, kernel_size=8, stride=4),
            nn.ReLU(inplace=True),
            nn.Conv2d(c1, c2, kernel_size=4, stride=2),
            nn.ReLU(inplace=True),
            nn.Conv2d(c2, c3, kernel_size=3, stride=1),
            nn.ReLU(inplace=True),
        )
        _channels_last(self.conv)
        self.fc = nn.Linear(c3 * 7 * 7, feature_dim)

    def forward(self, fpv: torch.Tensor) -> torch.Tensor:
        """:param fpv: [N, 84, 84] mask. :returns: [N, F]."""
        return self._features(fpv)


class BEVEncoder(_Encoder):
    """L-CNN: BEV traversability map [N, 64, 64] -> F_l [N, F].

    Shapes: input [N, 64, 64]; conv maps (default ``channels``) [N, 16, 32, 32] ->
    [N, 32, 16, 16] -> [N, 32, 8, 8]; output [N, F].
    """

    def __init__(self, feature_dim: int = 256, channels: tuple[int, int, int] = (16, 32, 32)):
        super().__init__()
        c1, c2, c3 = (int(c) for c in channels)
        self.conv = nn.Sequential(
            nn.Conv2d(1, c1, kernel_size=5, stride=2, padding=2),
            nn.ReLU(inplace=True),
            nn.Conv2d(c1, c2, kernel_size=3, stride=2, padding=1),
            nn.ReLU(inplace=True),
            nn.Conv2d(c2, c3, kernel_size=3, stride=2, padding=1),
            nn.ReLU(inplace=True),
        )
        _channels_last(self.conv)
        self.fc = nn.Linear(c3 * 8 * 8, feature_dim)

    def forward(self, bev: torch.Tensor) -> torch.Tensor:
        """:param bev: [N, 64, 64] mask. :returns: [N, F]."""
        return self._features(bev)
