"""BEV network (our CADNet stand-in): the scatter against a slow loop, the grid, bad input."""

from __future__ import annotations

import math

import pytest
import torch

from drlth.errors import ConfigError, SensorDataError
from drlth.perception.bevnet import (
    BevNet,
    BevNetConfig,
    pad_point_clouds,
    point_cells,
    scatter_max,
)
from drlth.sim.sensors.bev import bev_tables
from drlth.sim.sensors.config import SensorConfig


def _cloud(n: int, extent: float = 18.0, features: int = 4) -> torch.Tensor:
    """Points in a square of half side ``extent`` [m] (some outside the 15 m grid)."""
    pts = torch.rand(n, features) * 2 - 1
    pts[:, :2] *= extent
    pts[:, 2] = pts[:, 2] * 1.5 + 0.5
    return pts


def test_grid_is_the_simulators_bev_map():
    sensors = SensorConfig()
    cfg = BevNetConfig()
    assert (cfg.grid_size, cfg.cell) == (sensors.bev_size, sensors.bev_cell)
    custom = BevNetConfig.from_sensors(SensorConfig(bev_size=32, bev_cell=0.5))
    assert (custom.grid_size, custom.cell) == (32, 0.5)
    assert BevNet(custom).eval()(_cloud(50)[None]).shape == (1, 1, 32, 32)
    with pytest.raises(ConfigError, match="multiple of 4"):
        BevNetConfig(grid_size=30)


def test_point_cells_agree_with_the_sim_bev_layout():
    """A point at each cell centre of drlth.sim.sensors.bev's tables falls in that cell."""
    s = SensorConfig()
    t = bev_tables(s.bev_size, s.bev_cell, s.beams, s.lidar_range)
    pts = torch.zeros(1, t.x.size, 3, dtype=torch.float64)
    pts[0, :, 0] = torch.from_numpy(t.x)
    pts[0, :, 1] = torch.from_numpy(t.y)
    flat, dx, dy = point_cells(pts, None, s.bev_size, s.bev_cell)
    assert torch.equal(flat[0], torch.arange(t.x.size))
    assert dx.abs().max() < 1e-9 and dy.abs().max() < 1e-9
    # ahead and left is row 0 / column 0; the extent ends at +-15 m
    c = s.bev_cell
    probe = torch.tensor([[[14.99, 14.99, 0.0], [15.01, 0.0, 0.0], [0.0, -15.01, 0.0],
                           [-14.99, -14.99, 0.0], [0.01, 0.01, 0.0]]])  # fmt: skip
    flat, _, _ = point_cells(probe, None, 64, c)
    assert flat[0].tolist() == [0, 64 * 64, 64 * 64, 64 * 64 - 1, 31 * 64 + 31]


def _slow_scatter(feats, points, mask, size, cell):
    """Per-cell max and count, one point at a time, cells by math.floor."""
    b, p, c = feats.shape
    grid = [[[0.0] * c for _ in range(size * size)] for _ in range(b)]
    seen = [[0] * (size * size) for _ in range(b)]
    for bi in range(b):
        for pi in range(p):
            if not mask[bi, pi]:
                continue
            x, y = float(points[bi, pi, 0]), float(points[bi, pi, 1])
            i = math.floor(size / 2 - x / cell)
            j = math.floor(size / 2 - y / cell)
            if not (0 <= i < size and 0 <= j < size):
                continue
            k = i * size + j
            f = feats[bi, pi].tolist()
            grid[bi][k] = f if seen[bi][k] == 0 else [max(a, v) for a, v in zip(grid[bi][k], f)]
            seen[bi][k] += 1
    return torch.tensor(grid), torch.tensor(seen, dtype=torch.float32)


def test_scatter_max_matches_a_slow_loop():
    model = BevNet(BevNetConfig(grid_size=16, cell=2.0, mlp_widths=(8,), unet_widths=(8, 8)))
    # many points per cell: a 16 x 16 grid of 2 m cells with 600 points
    pts, mask = pad_point_clouds([_cloud(600), _cloud(350), _cloud(0)])
    mask[0, ::7] = False
    with torch.no_grad():
        flat, dx, dy = point_cells(pts, mask, 16, 2.0)
        x = torch.cat([pts[..., :3] / model.half_extent, pts[..., 3:], dx[..., None],
                       dy[..., None]], dim=-1)  # fmt: skip
        feats = model.point_mlp(x)
        grid, count = scatter_max(feats, flat, 256)
        ref_grid, ref_count = _slow_scatter(feats, pts, mask, 16, 2.0)
        torch.testing.assert_close(grid, ref_grid, atol=0, rtol=0)
        torch.testing.assert_close(count, ref_count, atol=0, rtol=0)
        assert count.sum() > 0 and (count > 1).any()  # cells with several points
        enc = model.encode_points(pts, mask)  # [B, C + 1, S, S]
        torch.testing.assert_close(enc[:, :-1].flatten(2).transpose(1, 2), ref_grid)
        torch.testing.assert_close(enc[:, -1].flatten(1), torch.log1p(ref_count))


def test_include_self_does_not_matter_for_nonnegative_features():
    """The ONNX graph includes the zero grid in the max; for features >= 0 that is equal."""
    feats = torch.rand(2, 40, 3)
    flat = torch.randint(0, 11, (2, 40))  # 10 = the spare cell
    grid, _ = scatter_max(feats, flat, 10)
    idx = (flat + torch.arange(2).view(2, 1) * 11).reshape(-1, 1).expand(-1, 3)
    incl = torch.zeros(22, 3).scatter_reduce(0, idx, feats.reshape(-1, 3), "amax")
    torch.testing.assert_close(grid, incl.view(2, 11, 3)[:, :10], atol=0, rtol=0)


def test_points_outside_the_grid_and_padding_are_ignored():
    model = BevNet().eval()
    inside = _cloud(300, extent=14.0)
    outside = _cloud(200, extent=40.0)
    outside = outside[(outside[:, :2].abs() > 15.0).any(dim=1)]
    garbage = torch.full((30, 4), 1e6)
    with torch.no_grad():
        ref = model(inside[None])
        both = model(torch.cat([outside[:50], inside, outside[50:]])[None])
        pts, mask = pad_point_clouds([inside])
        padded = torch.cat([pts, garbage[None]], dim=1)
        pmask = torch.cat([mask, torch.zeros(1, 30, dtype=torch.bool)], dim=1)
        with_pad = model(padded, pmask)
        only_out = model.encode_points(outside[None], None)
    torch.testing.assert_close(both, ref)
    torch.testing.assert_close(with_pad, ref)
    assert only_out.abs().sum() == 0  # nothing in the grid: every cell empty (0)


def test_batched_equals_one_cloud_at_a_time_and_empty_cloud_works():
    model = BevNet().eval()
    clouds = [_cloud(120), torch.zeros(0, 4), _cloud(40)]
    with torch.no_grad():
        batched = model(*pad_point_clouds(clouds))
        single = torch.cat([model(c[None]) for c in clouds])
        empty = model(torch.zeros(1, 0, 4), torch.zeros(1, 0, dtype=torch.bool))
    assert batched.shape == (3, 1, 64, 64) and empty.shape == (1, 1, 64, 64)
    torch.testing.assert_close(batched, single, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(batched[1:2], empty, atol=1e-5, rtol=1e-5)
    assert torch.isfinite(empty).all()


def test_nan_points_are_a_clear_error():
    model = BevNet().eval()
    pts = _cloud(20)[None].clone()
    pts[0, 7, 2] = float("nan")
    with pytest.raises(ValueError, match=r"points hold NaN or Inf .*cloud 0, point 7"):
        model(pts)
    assert isinstance(SensorDataError("x"), ValueError)
    mask = torch.ones(1, 20, dtype=torch.bool)
    mask[0, 7] = False  # a NaN in the padding is fine
    assert torch.isfinite(model(pts, mask)).all()
    with pytest.raises(SensorDataError, match=r"\[B, P, 4\]"):
        model(torch.zeros(1, 10, 3))
    with pytest.raises(SensorDataError, match="mask"):
        model(pts, torch.ones(1, 19, dtype=torch.bool))
    with pytest.raises(SensorDataError, match="one F"):
        pad_point_clouds([torch.zeros(3, 4), torch.zeros(3, 5)])
