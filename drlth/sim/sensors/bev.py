"""LiDAR BEV map: robot-centred, heading-up, 1 = seen free drivable ground.

Layout of the ``[S, S]`` map (S = 64, cell side ``c`` = 30 / 64 m): row 0 is
the farthest ahead, column 0 the robot's far left; the robot centre sits at the
image centre (the corner shared by cells 31 and 32). Cell (i, j) has its
centre at robot-frame ``x = (S/2 - 0.5 - i) c`` (forward),
``y = (S/2 - 0.5 - j) c`` (left).

A cell is 1 when its centre
(1) lies on a drivable, non-occluder map cell,
(2) is strictly closer than the LiDAR return of the beam nearest its azimuth
    (which also bounds it to the LiDAR range), and
(3) is not inside any disc or box (agents are splatted: each tests only the
    cells in its bounding box).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.sim.sensors.noise import draw, stream_key
from drlth.sim.sensors.raster import GroundPoints, mark_free_ground

STREAM_BEV_FLIP = np.int64(6)  # (an int64, not a literal: one compile of stream_key)


class BevTables(NamedTuple):
    """Per-cell constants, flattened row-major over [S, S], and the map's size (what
    :func:`bev_render` takes), read only."""

    x: np.ndarray
    """float64 [S*S] robot-frame forward coordinate of the cell centre [m]"""
    y: np.ndarray
    """float64 [S*S] robot-frame left coordinate [m]"""
    dist: np.ndarray
    """float64 [S*S] distance from the robot centre [m]"""
    beam: np.ndarray
    """int32 [S*S] index of the LiDAR beam nearest the cell's azimuth"""
    inner: np.ndarray
    """int32 [N] flat indices of the cells closer than the LiDAR range"""
    inner_x: np.ndarray
    """float64 [N] ``x`` of the inner cells (contiguous: the render streams through them)"""
    inner_y: np.ndarray
    """float64 [N] ``y`` of the inner cells"""
    inner_dist: np.ndarray
    """float64 [N] ``dist`` of the inner cells"""
    inner_beam: np.ndarray
    """int32 [N] ``beam`` of the inner cells"""
    size: int
    """S [cells]"""
    cell: float
    """cell side [m]"""


def bev_tables(size: int, cell: float, beams: int, max_range: float) -> BevTables:
    """Precompute the per-cell tables of a ``size`` x ``size`` BEV map."""
    idx = np.arange(size, dtype=np.float64)
    xs = (size / 2 - 0.5 - idx) * cell  # [S] by row
    ys = (size / 2 - 0.5 - idx) * cell  # [S] by column
    x = np.repeat(xs, size)
    y = np.tile(ys, size)
    ang = np.arctan2(y, x)
    beam = np.rint(ang / (2 * math.pi / beams)).astype(np.int64) % beams
    dist = np.hypot(x, y)
    inner = np.flatnonzero(dist < max_range).astype(np.int32)
    beam = beam.astype(np.int32)
    return BevTables(
        x=x,
        y=y,
        dist=dist,
        beam=beam,
        inner=inner,
        inner_x=np.ascontiguousarray(x[inner]),
        inner_y=np.ascontiguousarray(y[inner]),
        inner_dist=np.ascontiguousarray(dist[inner]),
        inner_beam=np.ascontiguousarray(beam[inner]),
        size=int(size),
        cell=float(cell),
    )


@njit(cache=True)
def bev_render(pose, discs, boxes, vis, tab, grid, cells, out):
    """BEV map of one environment (clean), written into ``out``.

    :param pose: float64 [3] robot x, y [m], yaw [rad] (world frame).
    :param discs: [Md, 4]; boxes: [Mb, 6] (see ARCHITECTURE.md).
    :param vis: float32 [R] per-beam visible range [m] (LiDAR ranges after weather).
    :param tab: :class:`BevTables` from :func:`bev_tables`.
    :param grid: :class:`~drlth.sim.sensors.raster.SensorMap` (its codes and raster).
    :param cells: int32 [2, >= N] scratch: map column and row of each inner cell.
    :param out: uint8 [S, S].
    """
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    bx = tab.x
    by = tab.y
    size = tab.size
    c = math.cos(yaw)
    s = math.sin(yaw)
    out[:] = 0
    flat = out.reshape(out.size)  # a view: cell p is flat[p] (no integer division per cell)
    ground = GroundPoints(tab.inner_x, tab.inner_y, tab.inner_dist, tab.inner_beam, tab.inner)
    mark_free_ground(pose, ground, vis, grid, cells, flat)
    half = size / 2 - 0.5
    invc = 1.0 / tab.cell
    bev_cells = BevCells(half, invc, size, bx, by)
    for i in range(discs.shape[0]):
        r = float(discs[i, 2])
        if r <= 0.0:
            continue
        wx = float(discs[i, 0]) - x
        wy = float(discs[i, 1]) - y
        rx = c * wx + s * wy
        ry = -s * wx + c * wy
        _zero_disc(rx, ry, r, bev_cells, out)
    for i in range(boxes.shape[0]):
        hl = float(boxes[i, 3])
        if hl <= 0.0:
            continue
        hw = float(boxes[i, 4])
        wx = float(boxes[i, 0]) - x
        wy = float(boxes[i, 1]) - y
        rx = c * wx + s * wy
        ry = -s * wx + c * wy
        psi = float(boxes[i, 2]) - yaw
        _zero_box(rx, ry, psi, hl, hw, bev_cells, out)


@njit(cache=True)
def _cell_range(lo, hi, half, invc, size):
    """Rows (or columns) whose centre coordinate lies in [lo, hi]."""
    i0 = int(math.ceil(half - hi * invc))
    i1 = int(math.floor(half - lo * invc))
    return max(i0, 0), min(i1, size - 1)


class BevCells(NamedTuple):
    """Where the cells of the map lie, as :func:`_zero_disc` and :func:`_zero_box` find
    the cells of an agent (built once per frame by :func:`bev_render`), read only."""

    half: float  #: S / 2 - 0.5, the centre's row (and column) coordinate [cells]
    invc: float  #: 1 / cell side [1/m]
    size: int  #: S [cells]
    bx: np.ndarray  #: float64 [S*S] ``BevTables.x``
    by: np.ndarray  #: float64 [S*S] ``BevTables.y``


@njit(cache=True)
def _zero_disc(rx, ry, r, bev_cells, out):
    """Zero the cells of ``out`` whose centre lies in the disc (rx, ry, r) (robot frame)
    of the map ``bev_cells`` (a :class:`BevCells`)."""
    half, invc, size, bx, by = bev_cells
    i0, i1 = _cell_range(rx - r, rx + r, half, invc, size)
    j0, j1 = _cell_range(ry - r, ry + r, half, invc, size)
    r2 = r * r
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            p = i * size + j
            ddx = bx[p] - rx
            ddy = by[p] - ry
            if ddx * ddx + ddy * ddy <= r2:
                out[i, j] = 0


@njit(cache=True)
def _zero_box(rx, ry, psi, hl, hw, bev_cells, out):
    """Zero the cells of ``out`` whose centre lies in the box (rx, ry, yaw psi, half-length
    hl, half-width hw; robot frame) of the map ``bev_cells`` (a :class:`BevCells`)."""
    half, invc, size, bx, by = bev_cells
    cp = math.cos(psi)
    sp = math.sin(psi)
    ex = abs(hl * cp) + abs(hw * sp)
    ey = abs(hl * sp) + abs(hw * cp)
    i0, i1 = _cell_range(rx - ex, rx + ex, half, invc, size)
    j0, j1 = _cell_range(ry - ey, ry + ey, half, invc, size)
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            p = i * size + j
            ddx = bx[p] - rx
            ddy = by[p] - ry
            lx = cp * ddx + sp * ddy
            ly = -sp * ddx + cp * ddy
            if abs(lx) <= hl and abs(ly) <= hw:
                out[i, j] = 0


@njit(cache=True)
def bev_flip(out, flip, seed, step):
    """Flip each cell with probability ``flip`` (hash of seed, step, cell)."""
    if flip <= 0.0:
        return
    size = out.shape[1]
    key = stream_key(seed, step, STREAM_BEV_FLIP)
    flat = out.reshape(out.size)
    for p in range(out.shape[0] * size):
        if draw(key, p) < flip:
            flat[p] = 1 - flat[p]
