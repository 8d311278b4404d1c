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
"""

from __future__ import annotations

import torch
from torch import nn


def mask_to_input(x: torch.Tensor) -> torch.Tensor:
    """Masks [N, Y, X] (uint8 {0,1} or float in [0, 1]) -> float [N, 1, Y, X] in [-1, 1]."""
    return x.to(torch.float32).unsqueeze(1) * 2.0 - 1.0


class FPVEncoder(nn.Module):
    """R-CNN: FPV traversability mask [N, 84, 84] -> F_r [N, F].

    Shapes: input [N, 84, 84]; conv maps [N, 16, 20, 20] -> [N, 32, 9, 9] -> [N, 32, 7, 7];
    output [N, F].
    """

    def __init__(self, feature_dim: int = 256) -> None:
        super().__init__()
        self.conv = nn.Sequential(
            nn.Conv2d(1, 16, kernel_size=8, stride=4),
            nn.ReLU(),
            nn.Conv2d(16, 32, kernel_size=4, stride=2),
            nn.ReLU(),
            nn.Conv2d(32, 32, kernel_size=3, stride=1),
            nn.ReLU(),
        )
        self.fc = nn.Linear(32 * 7 * 7, feature_dim)

    def forward(self, fpv: torch.Tensor) -> torch.Tensor:
        """:param fpv: [N, 84, 84] mask. :returns: [N, F]."""
        x = self.conv(mask_to_input(fpv))  # [N, 32, 7, 7]
        return self.fc(x.flatten(1))


class BEVEncoder(nn.Module):
    """L-CNN: BEV traversability map [N, 64, 64] -> F_l [N, F].

    Shapes: input [N, 64, 64]; conv maps [N, 16, 32, 32] -> [N, 32, 16, 16] -> [N, 32, 8, 8];
    output [N, F].
    """

    def __init__(self, feature_dim: int = 256) -> None:
        super().__init__()
        self.conv = nn.Sequential(
            nn.Conv2d(1, 16, kernel_size=5, stride=2, padding=2),
            nn.ReLU(),
            nn.Conv2d(16, 32, kernel_size=3, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(32, 32, kernel_size=3, stride=2, padding=1),
            nn.ReLU(),
        )
        self.fc = nn.Linear(32 * 8 * 8, feature_dim)

    def forward(self, bev: torch.Tensor) -> torch.Tensor:
        """:param bev: [N, 64, 64] mask. :returns: [N, F]."""
        x = self.conv(mask_to_input(bev))  # [N, 32, 8, 8]
        return self.fc(x.flatten(1))
