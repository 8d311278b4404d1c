"""The BEV network, our stand-in for DRL-TH's CADNet: LiDAR points -> BEV traversability logits.

DRL-TH (Sec. III-C, IV-A) turns VLP-16 point clouds (points within 15 m) into a 64x64 BEV
map of traversable / non-traversable cells with CADNet (Xie et al. 2023), which has no
public description or code. This network takes its place; it is ours, not CADNet.

Architecture (PointPillars-like encoder, U-Net decoder):

1. **Per-point MLP.** Each point ``(x, y, z, f_3, ..., f_{F-1})`` in the robot frame
   (x forward, y left, z up [m]; the extra features are e.g. intensity and ring) becomes
   ``[x/h, y/h, z/h, f_3.., dx, dy]``, where ``h`` is the grid's half extent (15 m) and
   ``(dx, dy)`` the point's offset from its cell centre in cells (in [-0.5, 0.5)). Two
   Linear + ReLU layers (``mlp_widths``, 32 and 64) give a feature ``phi(p) >= 0``.
2. **Scatter-max onto the grid.** Cell :math:`u` gets
   :math:`g_u = \\max_{p \\in u} \\phi(p)` (``torch.Tensor.scatter_reduce(..., "amax",
   include_self=False)``), plus one channel :math:`\\log(1 + n_u)` with :math:`n_u` the
   number of points in the cell. *Decision*: an empty cell is 0 in every channel. Since
   :math:`\\phi \\ge 0` (the MLP ends with a ReLU) 0 is the least a feature can be, and the
   count channel, 0 exactly when the cell is empty, tells an empty cell from one whose
   points all map to zero; a learned empty value would add nothing the first conv's bias
   cannot do. Points outside the grid and padding points (``mask`` False) are dropped
   (routed to a spare cell that is cut off).
3. **U-Net.** Three levels (``unet_widths`` 32, 64, 128 at 64x64, 32x32, 16x16), each two
   3x3 conv + BN + ReLU; max-pool down, 2x2 transposed conv up, skip concatenation; a 1x1
   conv to one logit per cell (traversable > 0).

The grid is the simulator's BEV map (:mod:`drlth.sim.sensors.bev`): ``S`` cells of side ``c``
from :class:`drlth.sim.sensors.config.SensorConfig`, heading-up, row 0 the farthest ahead,
column 0 the far left, the robot at the centre; cell ``(i, j)`` has its centre at
``x = (S/2 - 0.5 - i) c``, ``y = (S/2 - 0.5 - j) c``, so a point falls in
``i = floor(S/2 - x/c)``, ``j = floor(S/2 - y/c)``.

Point clouds of different sizes are batched as a padded ``[B, P, F]`` tensor with a
``[B, P]`` validity mask (:func:`pad_point_clouds`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from drlth.errors import ConfigError, SensorDataError
from drlth.sim.sensors.config import SensorConfig

_SENSORS = SensorConfig()


@dataclass(frozen=True)
class BevNetConfig:
    """BEV network hyper-parameters; the grid defaults to the simulator's BEV map."""

    point_features: int = 4
    """features per point: x, y, z [m, robot frame] first, then e.g. intensity, ring"""
    mlp_widths: tuple[int, ...] = (32, 64)
    """widths of the per-point MLP (its last is the scattered feature size)"""
    unet_widths: tuple[int, ...] = (32, 64, 128)
    """channels of the U-Net levels, full resolution first"""
    grid_size: int = _SENSORS.bev_size
    """BEV side S [cells] (SensorConfig.bev_size)"""
    cell: float = _SENSORS.bev_cell
    """BEV cell side c [m] (SensorConfig.bev_cell)"""

    def __post_init__(self) -> None:
        if self.point_features < 3:
            raise ConfigError(f"bevnet.point_features must be >= 3, got {self.point_features}")
        if not self.mlp_widths or not self.unet_widths:
            raise ConfigError("bevnet.mlp_widths and unet_widths must be non-empty")
        if any(w < 1 for w in (*self.mlp_widths, *self.unet_widths)):
            raise ConfigError("bevnet widths must be >= 1")
        if not self.cell > 0:
            raise ConfigError(f"bevnet.cell must be > 0, got {self.cell}")
        down = 2 ** (len(self.unet_widths) - 1)
        if self.grid_size < down or self.grid_size % down:
            raise ConfigError(
                f"bevnet.grid_size {self.grid_size} must be a multiple of {down} "
                f"({len(self.unet_widths)} U-Net levels)"
            )

    @classmethod
    def from_sensors(cls, sensors: SensorConfig, **kw) -> BevNetConfig:
        """The config whose grid is ``sensors``' BEV map."""
        return cls(grid_size=sensors.bev_size, cell=sensors.bev_cell, **kw)


def pad_point_clouds(clouds: Sequence[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """Batch clouds ``[P_b, F]`` into ``points [B, P_max, F]`` (zero padded) and ``mask [B,
    P_max]`` (True on real points). Empty clouds are fine.

    :raises SensorDataError: no cloud, a cloud that is not 2-D, or differing F.
    """
    if len(clouds) == 0:
        raise SensorDataError("pad_point_clouds: no point cloud given")
    feats = {int(c.shape[-1]) if c.dim() == 2 else -1 for c in clouds}
    if len(feats) != 1 or -1 in feats:
        shapes = [tuple(c.shape) for c in clouds]
        raise SensorDataError(f"point clouds must all be [P, F] with one F, got {shapes}")
    f = feats.pop()
    p_max = max(int(c.shape[0]) for c in clouds)
    points = torch.zeros(len(clouds), p_max, f, dtype=clouds[0].dtype)
    mask = torch.zeros(len(clouds), p_max, dtype=torch.bool)
    for b, c in enumerate(clouds):
        points[b, : c.shape[0]] = c
        mask[b, : c.shape[0]] = True
    return points, mask


def check_points(points: torch.Tensor, mask: torch.Tensor | None, features: int) -> None:
    """Raise :class:`SensorDataError` (a ValueError) unless ``points`` is a float [B, P,
    features] whose valid points are finite and ``mask`` a matching [B, P] bool."""
    if points.dim() != 3 or points.shape[-1] != features:
        raise SensorDataError(
            f"points must have shape [B, P, {features}], got {tuple(points.shape)}"
        )
    if not points.is_floating_point():
        raise SensorDataError(f"points must be a float tensor, got {points.dtype}")
    if mask is not None and (mask.shape != points.shape[:2] or mask.dtype != torch.bool):
        raise SensorDataError(
            f"mask must be a bool [B, P] = {tuple(points.shape[:2])}, got "
            f"{mask.dtype} {tuple(mask.shape)}"
        )
    bad = ~torch.isfinite(points).all(dim=-1)  # [B, P]
    if mask is not None:
        bad &= mask
    if bool(bad.any()):
        b, p = (int(v) for v in torch.nonzero(bad)[0])
        raise SensorDataError(
            f"points hold NaN or Inf ({int(bad.sum())} points; first: cloud {b}, point {p})"
        )


def point_cells(
    points: torch.Tensor, mask: torch.Tensor | None, size: int, cell: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The BEV cell of each point.

    :returns: ``flat [B, P]`` int64 cell ``i * S + j``, or ``S * S`` for a point outside the
        grid or masked out; ``dx, dy [B, P]`` the offsets from the cell centre [cells].
    """
    u = size / 2 - points[..., 0] / cell  # [B, P] row coordinate (forward is up)
    v = size / 2 - points[..., 1] / cell  # [B, P] column coordinate (left is left)
    i = torch.floor(u)
    j = torch.floor(v)
    inside = (i >= 0) & (i < size) & (j >= 0) & (j < size)
    if mask is not None:
        inside = inside & mask
    flat = torch.where(inside, i * size + j, torch.full_like(i, size * size)).long()
    return flat, (i + 0.5) - u, (j + 0.5) - v


class _ScatterND(torch.autograd.Function):
    """``data`` with each row ``updates[k]`` reduced (``max`` or ``add``) into row
    ``index[k, 0]``; exports as ONNX ``ScatterND`` (opset 18 for ``max``). Export only: it has
    no backward. Shapes: ``data [M, ...]``, ``index [N, 1]`` int64, ``updates [N, ...]``."""

    @staticmethod
    def forward(ctx, data, index, updates, reduction: str):  # noqa: D102
        out = data.clone()
        if reduction == "max":
            return out.index_reduce_(0, index[:, 0], updates, "amax", include_self=True)
        return out.index_add_(0, index[:, 0], updates)

    @staticmethod
    def symbolic(g, data, index, updates, reduction: str):  # noqa: D102
        return g.op("ScatterND", data, index, updates, reduction_s=reduction)


def scatter_max(
    feats: torch.Tensor, flat: torch.Tensor, n_cells: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-cell max of point features and per-cell point counts.

    :param feats: ``[B, P, C]``, >= 0.
    :param flat: ``[B, P]`` in ``[0, n_cells]``; ``n_cells`` is the spare (dropped) cell.
    :returns: ``grid [B, n_cells, C]`` (0 where empty) and ``count [B, n_cells]``.
    """
    b, p, c = feats.shape
    offset = torch.arange(b, device=flat.device).view(b, 1) * (n_cells + 1)
    idx = (flat + offset).reshape(b * p)  # [B*P] into the [B*(n_cells+1)] flat grid
    grid = feats.new_zeros(b * (n_cells + 1), c)
    ones = feats.new_ones(b * p)
    if torch.onnx.is_in_onnx_export():
        # Exported as ONNX ScatterND (one index per point, a row of C features each): ONNX
        # Runtime's ScatterElements, which scatter_reduce exports to, loops over all B*P*C
        # elements behind an If that copies them, and was 40x slower on a 28,800-point scan
        # (docs/PERCEPTION.md, "Latency"). ScatterND cannot leave out the initial value; with
        # feats >= 0 and a zero grid, max(0, max feats) is max feats: the same result.
        col = idx.view(-1, 1)  # [B*P, 1]
        grid = _ScatterND.apply(grid, col, feats.reshape(b * p, c), "max")
        count = _ScatterND.apply(feats.new_zeros(b * (n_cells + 1)), col, ones, "add")
    else:
        grid = grid.scatter_reduce(
            0,
            idx.view(-1, 1).expand(-1, c),
            feats.reshape(b * p, c),
            reduce="amax",
            include_self=False,
        )
        # scatter_add, not index_add: the ONNX exporter turns index_add into a plain
        # scatter, which keeps one of several points of a cell instead of their sum.
        count = feats.new_zeros(b * (n_cells + 1)).scatter_add(0, idx, ones)
    grid = grid.view(b, n_cells + 1, c)[:, :n_cells]  # [B, S*S, C]
    count = count.view(b, n_cells + 1)[:, :n_cells]  # [B, S*S]
    return grid, count


class _DoubleConv(nn.Sequential):
    def __init__(self, cin: int, cout: int) -> None:
        super().__init__(
            nn.Conv2d(cin, cout, 3, padding=1, bias=False),
            nn.BatchNorm2d(cout),
            nn.ReLU(inplace=True),
            nn.Conv2d(cout, cout, 3, padding=1, bias=False),
            nn.BatchNorm2d(cout),
            nn.ReLU(inplace=True),
        )


class UNet(nn.Module):
    """A small U-Net. Shapes: ``[B, C_in, Y, X] -> [B, C_out, Y, X]`` (Y, X multiples of
    2^(levels - 1))."""

    def __init__(self, in_channels: int, widths: Sequence[int], out_channels: int = 1) -> None:
        super().__init__()
        w = list(widths)
        self.down = nn.ModuleList(
            [_DoubleConv(in_channels, w[0])] + [_DoubleConv(a, b) for a, b in zip(w, w[1:])]
        )
        self.up = nn.ModuleList(
            nn.ConvTranspose2d(b, a, 2, stride=2) for a, b in zip(w[:-1], w[1:])
        )
        self.merge = nn.ModuleList(_DoubleConv(2 * a, a) for a in w[:-1])
        self.head = nn.Conv2d(w[0], out_channels, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skips = []
        for k, block in enumerate(self.down):
            if k:
                x = F.max_pool2d(x, 2)
            x = block(x)
            skips.append(x)
        x = skips.pop()
        for k in reversed(range(len(self.up))):
            x = self.merge[k](torch.cat([self.up[k](x), skips.pop()], dim=1))
        return self.head(x)


class BevNet(nn.Module):
    """Points -> BEV traversability logits (our CADNet stand-in; see the module docstring).

    Shapes: ``points [B, P, F]``, ``mask [B, P]`` bool (None: all valid) ->
    ``logits [B, 1, S, S]``.
    """

    def __init__(self, cfg: BevNetConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg or BevNetConfig()
        layers: list[nn.Module] = []
        cin = self.cfg.point_features + 2  # + (dx, dy)
        for w in self.cfg.mlp_widths:
            layers += [nn.Linear(cin, w), nn.ReLU()]
            cin = w
        self.point_mlp = nn.Sequential(*layers)
        self.unet = UNet(cin + 1, self.cfg.unet_widths, 1)  # + log(1 + count)
        self.half_extent = self.cfg.grid_size * self.cfg.cell / 2  # [m]

    def encode_points(self, points: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """The scattered BEV feature grid ``[B, C + 1, S, S]`` (U-Net input)."""
        s = self.cfg.grid_size
        if mask is not None:  # padding may hold anything: keep it out of the MLP
            points = torch.where(mask.unsqueeze(-1), points, torch.zeros_like(points))
        flat, dx, dy = point_cells(points, mask, s, self.cfg.cell)
        x = torch.cat(
            [points[..., :3] / self.half_extent, points[..., 3:], dx[..., None], dy[..., None]],
            dim=-1,
        )  # [B, P, F + 2]
        feats = self.point_mlp(x)  # [B, P, C]
        grid, count = scatter_max(feats, flat, s * s)  # [B, S*S, C], [B, S*S]
        grid = torch.cat([grid, torch.log1p(count).unsqueeze(-1)], dim=-1)  # [B, S*S, C+1]
        b = points.shape[0]
        return grid.transpose(1, 2).reshape(b, -1, s, s)  # [B, C+1, S, S]

    def forward(self, points: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        if not torch.jit.is_tracing():
            check_points(points, mask, self.cfg.point_features)
        return self.unet(self.encode_points(points, mask))  # [B, 1, S, S]
