"""Map rasters for the sensors: packed cell codes and the occluder ray tracer.

The drivable and occluder rasters are packed into one uint8 code raster (one
memory read per lookup). Rays through occluder cells (buildings) are traced
exactly, cell boundary by cell boundary (Amanatides-Woo DDA), but in open space
the tracer leaps ahead by a precomputed clearance: the Chebyshev (L-infinity)
distance ``k`` in cells from a cell to the nearest occluder cell bounds the
Euclidean distance from any point of the cell to any occluder cell by
``k - 1`` cells, so a leap of ``k - 1`` cannot skip an occluder. The hit is
still found by the exact DDA near the occluder: the result equals a pure DDA.

Coordinates in the tracer are in cell units relative to the raster origin:
``gx = (x - origin[0]) / resolution``, ``gy = (y - origin[1]) / resolution``;
cell (row, col) = (floor(gy), floor(gx)) as in ARCHITECTURE.md.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.errors import MapError

DRIVABLE = np.uint8(1)
OCCLUDER = np.uint8(2)
_FAR = 1 << 30


class SensorMap(NamedTuple):
    """The map as the sensors read it (built once by
    :class:`~drlth.sim.sensors.rig.SensorRig`), read only."""

    code: np.ndarray
    """uint8 [Y, X] packed codes (bit 0 drivable, bit 1 occluder; :func:`pack_map`)"""
    clear: np.ndarray
    """uint8 [Y, X] Chebyshev clearance of the occluders (:func:`chebyshev_clearance`)"""
    ox: float
    """world x of the corner of cell (0, 0) [m]"""
    oy: float
    """world y of the corner of cell (0, 0) [m]"""
    res: float
    """cell side [m]"""


def pack_map(drivable: np.ndarray, occluder: np.ndarray) -> np.ndarray:
    """Pack the rasters into codes: bit 0 drivable, bit 1 occluder.

    :param drivable: bool/uint8 [Y, X], nonzero = drivable.
    :param occluder: bool/uint8 [Y, X], nonzero = blocks the LiDAR and the camera.
    :returns: uint8 [Y, X] C-contiguous.
    :raises MapError: on shape mismatch or an empty raster.
    """
    drivable = np.asarray(drivable)
    occluder = np.asarray(occluder)
    if drivable.ndim != 2 or drivable.shape != occluder.shape or drivable.size == 0:
        raise MapError(
            "drivable and occluder rasters must be non-empty 2-D arrays of the same shape, got "
            f"{drivable.shape} and {occluder.shape}"
        )
    code = (drivable != 0).astype(np.uint8) | ((occluder != 0).astype(np.uint8) << 1)
    return np.ascontiguousarray(code)


@njit(cache=True)
def chebyshev_clearance(code: np.ndarray) -> np.ndarray:
    """L-infinity distance [cells] from each cell to the nearest occluder cell.

    0 on occluder cells, 1 on their 8 neighbours, ...; capped at 255 (also
    when the map has no occluder). Exact two-pass chessboard transform. uint8
    keeps the raster small enough for the caches: the tracer is bound by the
    latency of these lookups.

    :param code: uint8 [Y, X] packed codes.
    :returns: uint8 [Y, X].
    """
    ny, nx = code.shape
    d = np.empty((ny, nx), np.int32)
    for i in range(ny):
        for j in range(nx):
            d[i, j] = 0 if (code[i, j] & 2) else _FAR
    for i in range(ny):
        for j in range(nx):
            v = d[i, j]
            if v == 0:
                continue
            if j > 0:
                v = min(v, d[i, j - 1] + 1)
            if i > 0:
                v = min(v, d[i - 1, j] + 1)
                if j > 0:
                    v = min(v, d[i - 1, j - 1] + 1)
                if j < nx - 1:
                    v = min(v, d[i - 1, j + 1] + 1)
            d[i, j] = v
    for i in range(ny - 1, -1, -1):
        for j in range(nx - 1, -1, -1):
            v = d[i, j]
            if v == 0:
                continue
            if j < nx - 1:
                v = min(v, d[i, j + 1] + 1)
            if i < ny - 1:
                v = min(v, d[i + 1, j] + 1)
                if j < nx - 1:
                    v = min(v, d[i + 1, j + 1] + 1)
                if j > 0:
                    v = min(v, d[i + 1, j - 1] + 1)
            d[i, j] = v
    out = np.empty((ny, nx), np.uint8)
    for i in range(ny):
        for j in range(nx):
            out[i, j] = min(d[i, j], 255)
    return out


@njit(cache=True)
def _enter_rect(px, py, dx, dy, t, nx, ny):
    """Smallest t' >= t at which the ray is inside [0, nx] x [0, ny]; -1 if never."""
    t0 = t
    t1 = 1e300
    if dx != 0.0:
        a = (0.0 - px) / dx
        b = (nx - px) / dx
        t0 = max(t0, min(a, b))
        t1 = min(t1, max(a, b))
    elif px < 0.0 or px >= nx:
        return -1.0
    if dy != 0.0:
        a = (0.0 - py) / dy
        b = (ny - py) / dy
        t0 = max(t0, min(a, b))
        t1 = min(t1, max(a, b))
    elif py < 0.0 or py >= ny:
        return -1.0
    if t0 >= t1:
        return -1.0
    return t0


@njit(cache=True)
def trace_occluders(px, py, dx, dy, tmax, clear):
    """Distance to the first occluder cell along a ray, in cell units.

    :param px, py: ray origin [cells] (grid coordinates, see the module docstring).
    :param dx, dy: unit direction (world frame).
    :param tmax: [cells] stop there.
    :param clear: uint8 [Y, X] from :func:`chebyshev_clearance` (0 = occluder);
        cells outside the raster never occlude.
    :returns: t of the entry into the first occluder cell, 0 if the origin is in
        one, ``tmax`` when none is met before ``tmax``.
    """
    ny, nx = clear.shape
    t = 0.0
    ix = int(math.floor(px))
    iy = int(math.floor(py))
    stepx = 1 if dx > 0.0 else -1
    stepy = 1 if dy > 0.0 else -1
    while t < tmax:
        if ix < 0 or ix >= nx or iy < 0 or iy >= ny:
            te = _enter_rect(px, py, dx, dy, t, float(nx), float(ny))
            if te < 0.0 or te >= tmax:
                return tmax
            t = te
            ix = min(max(int(math.floor(px + t * dx)), 0), nx - 1)
            iy = min(max(int(math.floor(py + t * dy)), 0), ny - 1)
            continue
        k = clear[iy, ix]
        if k == 0:
            return t
        if k >= 2:
            t += k - 1
            ix = int(math.floor(px + t * dx))
            iy = int(math.floor(py + t * dy))
            continue
        # exact DDA step to the next cell
        tx = ((ix + (1 if dx > 0.0 else 0)) - px) / dx if dx != 0.0 else 1e300
        ty = ((iy + (1 if dy > 0.0 else 0)) - py) / dy if dy != 0.0 else 1e300
        if tx < ty:
            t = max(t, tx)
            ix += stepx
        else:
            t = max(t, ty)
            iy += stepy
    return tmax


class Ray(NamedTuple):
    """One ray of :func:`trace_occluders4` from the shared origin."""

    dx: float
    """float64 x of the unit direction (world frame)"""
    dy: float
    """float64 y of the unit direction"""
    tmax: float
    """float64 [cells] stop there"""


@njit(cache=True, inline="always")
def _trace_step(px, py, ray, clear, t, ix, iy):
    """One pass of the loop of :func:`trace_occluders` along ``ray`` (a :class:`Ray`):
    returns (t, ix, iy, done).

    When done, ``t`` is what :func:`trace_occluders` returns.
    """
    dx, dy, tmax = ray
    ny, nx = clear.shape
    if not (t < tmax):
        return tmax, ix, iy, True
    if ix < 0 or ix >= nx or iy < 0 or iy >= ny:
        te = _enter_rect(px, py, dx, dy, t, float(nx), float(ny))
        if te < 0.0 or te >= tmax:
            return tmax, ix, iy, True
        t = te
        ix = min(max(int(math.floor(px + t * dx)), 0), nx - 1)
        iy = min(max(int(math.floor(py + t * dy)), 0), ny - 1)
        return t, ix, iy, False
    k = clear[iy, ix]
    if k == 0:
        return t, ix, iy, True
    if k >= 2:
        t += k - 1
        ix = int(math.floor(px + t * dx))
        iy = int(math.floor(py + t * dy))
        return t, ix, iy, False
    tx = ((ix + (1 if dx > 0.0 else 0)) - px) / dx if dx != 0.0 else 1e300
    ty = ((iy + (1 if dy > 0.0 else 0)) - py) / dy if dy != 0.0 else 1e300
    if tx < ty:
        t = max(t, tx)
        ix += 1 if dx > 0.0 else -1
    else:
        t = max(t, ty)
        iy += 1 if dy > 0.0 else -1
    return t, ix, iy, False


@njit(cache=True)
def trace_occluders4(px, py, ray0, ray1, ray2, ray3, clear):
    """:func:`trace_occluders` of 4 rays from one origin (each a :class:`Ray`: direction
    and limit), traced in lockstep: returns the 4 results.

    The rays' chains of dependent lookups interleave, so 4 rays take little longer
    than 1; each result equals :func:`trace_occluders` exactly (the same steps per ray).
    """
    ix = int(math.floor(px))
    iy = int(math.floor(py))
    t0 = t1 = t2 = t3 = 0.0
    x0 = x1 = x2 = x3 = ix
    y0 = y1 = y2 = y3 = iy
    d0 = d1 = d2 = d3 = False
    while not (d0 and d1 and d2 and d3):
        if not d0:
            t0, x0, y0, d0 = _trace_step(px, py, ray0, clear, t0, x0, y0)
        if not d1:
            t1, x1, y1, d1 = _trace_step(px, py, ray1, clear, t1, x1, y1)
        if not d2:
            t2, x2, y2, d2 = _trace_step(px, py, ray2, clear, t2, x2, y2)
        if not d3:
            t3, x3, y3, d3 = _trace_step(px, py, ray3, clear, t3, x3, y3)
    return t0, t1, t2, t3


@njit(cache=True, inline="always")
def cell_index(f):
    """int32 of a floored coordinate, clamped to [-1, 2e9]: the bounds test stays exact."""
    return np.int32(min(max(f, -1.0), 2e9))


class GroundPoints(NamedTuple):
    """The ground points a sensor may see, in the robot frame (contiguous: the render
    streams through them; built from :class:`~drlth.sim.sensors.bev.BevTables`' inner
    cells or :class:`~drlth.sim.sensors.camera.CameraTables`' valid pixels), read only."""

    x: np.ndarray
    """float64 [N] forward coordinate [m]"""
    y: np.ndarray
    """float64 [N] left coordinate [m]"""
    dist: np.ndarray
    """float64 [N] distance from the sensor along the point's ray [m]"""
    ray: np.ndarray
    """int32 [N] the point's ray (an index into the rays' reach)"""
    index: np.ndarray
    """int32 [N] the point's flat index in the output"""


@njit(cache=True)
def mark_free_ground(pose, points, reach, grid, cells, flat):
    """Mark the seen points that lie on free drivable ground: ``flat[index[q]] = 1``.

    Point q of ``points`` (a :class:`GroundPoints`: robot frame ``x[q], y[q]`` [m], the
    robot at ``pose``, float64 [3] x, y [m], yaw [rad]) counts when it is nearer than the
    first obstacle on its ray, ``dist[q] < reach[ray[q]]``, and its map cell has code 1
    (drivable, not an occluder). Two passes: the map cells of all points over contiguous
    tables (branch-free, SIMD), then the tests.

    :param reach: [R] float: per ray, the distance to its first obstacle [m].
    :param grid: :class:`SensorMap`. :param cells: int32 [2, >= N] scratch.
    :param flat: uint8 [>= max(index) + 1] out.
    """
    px, py, dist, ray, index = points
    x = pose[0]
    y = pose[1]
    c = math.cos(pose[2])
    s = math.sin(pose[2])
    code = grid.code
    ox = grid.ox
    oy = grid.oy
    inv = 1.0 / grid.res
    ny, nx = code.shape
    n = index.shape[0]
    cols = cells[0]
    rows = cells[1]
    for q in range(n):
        wx = x + c * px[q] - s * py[q]
        wy = y + s * px[q] + c * py[q]
        cols[q] = cell_index(math.floor((wx - ox) * inv))
        rows[q] = cell_index(math.floor((wy - oy) * inv))
    for q in range(n):
        if dist[q] < reach[ray[q]]:
            col = cols[q]
            row = rows[q]
            if 0 <= col < nx and 0 <= row < ny and code[row, col] == 1:
                flat[index[q]] = 1
