"""BEV targets from labelled points: hand-built cells, a slow loop, the simulator's grid."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from drlth.perception.bevnet import point_cells
from drlth.perception.data import PointClass, rasterise_points
from drlth.perception.data.bevtarget import mirror_points, point_cells_np, raise_other_ground
from drlth.sim.sensors.bev import bev_tables
from drlth.sim.sensors.config import SensorConfig

S, C = 64, 30 / 64
D, G, O, I = PointClass.DRIVABLE, PointClass.OTHER_GROUND, PointClass.OBSTACLE, PointClass.IGNORE


def _centre(i, j):
    """Robot-frame (x, y) of the centre of cell (i, j) (drlth.sim.sensors.bev)."""
    return (S / 2 - 0.5 - i) * C, (S / 2 - 0.5 - j) * C


def test_hand_built_cells():
    cells = {  # cell -> classes of its points
        (10, 20): [D],
        (11, 20): [D, O],
        (12, 20): [G],
        (13, 20): [D, G, G],
        (14, 20): [D, D, G],
        (15, 20): [I],
        (16, 20): [O, O],
    }
    pts, cls = [], []
    for (i, j), cs in cells.items():
        for k, c in enumerate(cs):
            x, y = _centre(i, j)
            pts.append((x + 0.01 * k, y - 0.01 * k, 0.0, 0.5))
            cls.append(c)
    pts.append((100.0, 0.0, 0.0, 0.0))  # outside the grid: dropped
    cls.append(D)
    pts, cls = np.array(pts, np.float32), np.array(cls, np.uint8)
    t = rasterise_points(pts, cls, S, C)
    want = {(10, 20): 1, (11, 20): 0, (12, 20): 0, (13, 20): 0, (14, 20): 1, (16, 20): 0}
    for (i, j), v in want.items():
        assert t[i, j] == v, (i, j)
    assert t[15, 20] == 255  # only ignored points: empty
    assert (t == 255).sum() == S * S - len(want)
    t0 = rasterise_points(pts, cls, S, C, empty=0)
    assert t0[15, 20] == 0 and t0.sum() == 2


def _slow(points, classes, size, cell, empty):
    counts = {}
    for (x, y, *_), c in zip(points, classes):
        i, j = math.floor(size / 2 - float(x) / cell), math.floor(size / 2 - float(y) / cell)
        if 0 <= i < size and 0 <= j < size and c != I:
            counts.setdefault((i, j), [0, 0, 0, 0])[c] += 1
    out = np.full((size, size), empty, np.uint8)
    for (i, j), n in counts.items():
        out[i, j] = int(n[D] > 0 and n[O] == 0 and n[D] >= n[G])
    return out


@pytest.mark.parametrize("empty", [255, 0])
def test_against_a_slow_loop(empty):
    rng = np.random.default_rng(3)
    pts = rng.uniform(-17, 17, (3000, 4)).astype(np.float32)
    pts[:1500, :2] *= 0.2  # many points per cell near the centre
    cls = rng.choice(np.array([D, D, G, O, I], np.uint8), 3000)
    np.testing.assert_array_equal(
        rasterise_points(pts, cls, S, C, empty), _slow(pts, cls, S, C, empty)
    )


def test_grid_is_the_simulators_and_the_networks():
    cfg = SensorConfig()
    tab = bev_tables(cfg.bev_size, cfg.bev_cell, cfg.beams, cfg.lidar_range)
    pts = np.stack([tab.x, tab.y], axis=1).astype(np.float32)  # every cell centre, row-major
    flat = point_cells_np(pts, cfg.bev_size, cfg.bev_cell)
    np.testing.assert_array_equal(flat, np.arange(cfg.bev_size**2))
    flat_t, _, _ = point_cells(torch.from_numpy(pts)[None], None, cfg.bev_size, cfg.bev_cell)
    np.testing.assert_array_equal(flat_t[0].numpy(), flat)


def test_mirror_reverses_the_columns():
    rng = np.random.default_rng(4)
    pts = rng.uniform(-15, 15, (2000, 4)).astype(np.float32)
    cls = rng.choice(np.array([D, G, O], np.uint8), 2000)
    t = rasterise_points(pts, cls, S, C)
    np.testing.assert_array_equal(rasterise_points(mirror_points(pts), cls, S, C), t[:, ::-1])


def test_raise_other_ground_turns_sidewalk_into_walls_and_keeps_the_target():
    rng = np.random.default_rng(0)
    n = 300
    pts = np.zeros((n, 4), np.float32)
    pts[:, :2] = rng.uniform(-14, 14, (n, 2))
    cls = rng.choice(np.array([D, G, O, I], np.uint8), n)
    pts[:, 2] = np.where(cls == O, rng.uniform(0.2, 2.5, n), -1.1)
    pts[:, 3] = np.where(cls == O, rng.uniform(0.3, 0.5, n), 0.1)
    out = raise_other_ground(pts, cls, np.random.default_rng(1))
    g, o = cls == G, cls == O
    np.testing.assert_array_equal(out[:, :2], pts[:, :2])  # no point moves in the plane
    np.testing.assert_array_equal(out[~g], pts[~g])  # only other ground changes
    # each raised point carries the height and remission of one of the scan's obstacle points
    wall_feats = {tuple(r) for r in pts[o, 2:4].tolist()}
    assert all(tuple(r) in wall_feats for r in out[g, 2:4].tolist())
    assert (out[g, 2] > 0).all() and len(np.unique(out[g, 2])) > 1
    # a cell of sidewalk returns alone is not traversable before and after (a wall)
    raised = np.where(g, np.uint8(O), cls)
    flat = point_cells_np(pts, S, C)
    only_g = [f for f in np.unique(flat[g]) if f >= 0 and (cls[flat == f] == G).all()]
    assert only_g
    for t in (rasterise_points(pts, cls, S, C), rasterise_points(out, raised, S, C)):
        assert (t.ravel()[only_g] == 0).all()
    # the draw is the generator's: same seed, same heights
    np.testing.assert_array_equal(out, raise_other_ground(pts, cls, np.random.default_rng(1)))
    # nothing to raise, or nothing to copy from: unchanged
    no_walls = np.where(o, np.uint8(D), cls)
    np.testing.assert_array_equal(raise_other_ground(pts, no_walls, np.random.default_rng(1)), pts)
