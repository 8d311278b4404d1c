"""The static scene of the raw sensors: ground materials, road paint and street lights.

Everything here is built once per town, in NumPy, from the map's rasters and lanes:

* **materials** (``uint8 [Y, X]``, the ``M_*`` codes): the map's surface class per cell,
  with the sidewalk cells that touch a drivable cell marked as kerb;
* **paint** (``uint8 [2Y, 2X]``, half the map's cell side, the ``P_*`` codes): lane
  markings from the lane centre lines (a yellow solid line between opposing lanes, a white
  dashed line between lanes of one direction, a white solid edge line where a lane meets a
  shoulder or the road's edge) and zebra stripes on the crosswalk band in front of
  junctions; paint lies on drivable cells only, so it never changes a label;
* **street lights** (``uint8 [Y, X]``, 255 = full): the pools of light of lamps on the
  kerbs, about one per ``street_light_spacing`` square; a lamp is light only (it has no
  pole in the scene, as the FPV mask has none);
* the packed drivable / occluder codes and their clearance, the FPV's own
  (:func:`~drlth.sim.sensors.raster.pack_map`), so the label image reads what the FPV reads.

The per-episode look (colours, light, weather strength) is not stored: the kernels draw it
from each environment's seed (:mod:`drlth.sim.sensors.raw.appearance`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from drlth.errors import MapError
from drlth.maps.town import Surface
from drlth.sim.sensors.raster import chebyshev_clearance, pack_map

# ground materials (SceneArrays.material)
M_VOID = 0
M_ROAD = 1
M_SHOULDER = 2
M_SIDEWALK = 3
M_PARKING = 4
M_JUNCTION = 5
M_KERB = 6
N_MATERIALS = 7

# road paint (SceneArrays.paint)
P_NONE = 0
P_WHITE = 1
P_YELLOW = 2

_LINE_INSET_M = 0.12  # [m] an edge line lies this far inside the lane's edge
_PROBE_M = 0.6  # [m] the neighbour of a lane edge is read this far beyond it
_DASH_M = 3.0  # [m] dash and gap of a dashed lane line
_ZEBRA_M = 0.5  # [m] width of a zebra bar (and of the gap between two)
_SAMPLE_M = 0.05  # [m] spacing of the samples that paint a line (paint cells are 1/8 m)


class SceneArrays(NamedTuple):
    """The static rasters the raw-sensor kernels read (one town)."""

    cell: np.ndarray
    """uint8 [Y, X] what the kernels read per cell, in one byte: bits 0-1 the FPV's code
    (``code``), bits 2-4 the material, bits 5-6 the strongest paint of its 4 paint cells"""
    code: np.ndarray
    """uint8 [Y, X] bit 0 drivable, bit 1 occluder (the FPV's ``pack_map``)"""
    clear: np.ndarray
    """uint8 [Y, X] Chebyshev clearance of the occluders (the FPV's)"""
    material: np.ndarray
    """uint8 [Y, X] ``M_*`` ground material"""
    paint: np.ndarray
    """uint8 [2Y, 2X] ``P_*`` road paint at half the cell side"""
    light: np.ndarray
    """uint8 [Y, X] street-light illuminance (255 = a lamp's full pool)"""
    ox: float
    """[m] world x of the corner of cell (0, 0)"""
    oy: float
    res: float
    """[m] cell side"""
    block: int
    """cells per side of a building block (one height and colour)"""


class RawAgents(NamedTuple):
    """One environment's agents as the raw-sensor kernels take them: the simulator's
    primitives (``World.discs`` / ``World.boxes`` rows; empty slots 0) and the
    :class:`~drlth.sim.sensors.raw.config.SceneClass` of each slot."""

    discs: np.ndarray
    """float32 [Md, 4] x, y, radius, height (radius 0: empty slot)"""
    boxes: np.ndarray
    """float32 [Mb, 6] cx, cy, yaw, half-length, half-width, height (half-length 0: empty)"""
    dcls: np.ndarray
    """uint8 [Md] class of each disc slot (pedestrian, cyclist)"""
    bcls: np.ndarray
    """uint8 [Mb] class of each box slot (vehicle, parked car, barrier)"""


def materials(surface: np.ndarray) -> np.ndarray:
    """Ground material per cell: the surface class, sidewalk cells next to the road as kerb.

    :param surface: uint8 [Y, X] ``Surface`` codes.
    :returns: uint8 [Y, X] ``M_*`` codes.
    """
    surface = np.asarray(surface, np.uint8)
    table = np.zeros(256, np.uint8)
    table[Surface.DRIVING] = M_ROAD
    table[Surface.SHOULDER] = M_SHOULDER
    table[Surface.SIDEWALK] = M_SIDEWALK
    table[Surface.PARKING] = M_PARKING
    table[Surface.JUNCTION] = M_JUNCTION
    mat = table[surface]
    drive = np.isin(mat, (M_ROAD, M_SHOULDER, M_PARKING, M_JUNCTION))
    near = np.zeros_like(drive)
    near[1:] |= drive[:-1]
    near[:-1] |= drive[1:]
    near[:, 1:] |= drive[:, :-1]
    near[:, :-1] |= drive[:, 1:]
    mat[(mat == M_SIDEWALK) & near] = M_KERB
    return np.ascontiguousarray(mat)


def _cells(xy: np.ndarray, origin: np.ndarray, res: float, shape) -> tuple[np.ndarray, ...]:
    """(row, col, inside) of world points [N, 2] on a raster of cell side ``res``."""
    col = np.floor((xy[:, 0] - origin[0]) / res).astype(np.int64)
    row = np.floor((xy[:, 1] - origin[1]) / res).astype(np.int64)
    inside = (row >= 0) & (row < shape[0]) & (col >= 0) & (col < shape[1])
    return row, col, inside


def _lane_samples(town) -> tuple[np.ndarray, ...]:
    """Dense samples of the non-junction lanes: xy [N, 2], yaw, width, arc length [N]."""
    xs, yaws, widths, ss = [], [], [], []
    off = np.asarray(town.lane_offsets)
    for k in range(len(off) - 1):
        if town.lane_in_junction[k] or off[k + 1] - off[k] < 2:
            continue
        p = np.asarray(town.lane_xy[off[k] : off[k + 1]], np.float64)
        w = np.asarray(town.lane_width[off[k] : off[k + 1]], np.float64)
        s = np.asarray(town.lane_s[off[k] : off[k + 1]], np.float64)
        seg = np.diff(p, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        n = np.maximum(1, np.ceil(seg_len / _SAMPLE_M).astype(np.int64))
        idx = np.repeat(np.arange(len(seg)), n)
        frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
        xs.append(p[idx] + frac[:, None] * seg[idx])
        yaws.append(np.arctan2(seg[idx, 1], seg[idx, 0]))
        widths.append(w[idx] + frac * (w[idx + 1] - w[idx]))
        ss.append(s[idx] + frac * (s[idx + 1] - s[idx]))
    if not xs:
        z = np.zeros(0)
        return np.zeros((0, 2)), z, z, z
    return np.concatenate(xs), np.concatenate(yaws), np.concatenate(widths), np.concatenate(ss)


def road_paint(town, walk: np.ndarray | None = None) -> np.ndarray:
    """Lane markings and zebra stripes at half the map's cell side (module docstring).

    :param town: a :class:`~drlth.maps.TownMap` (rasters and lanes).
    :param walk: optional walk levels (:func:`drlth.sim.walkers.walk_levels`); its
        crosswalk band (level 3) gets zebra stripes.
    :returns: uint8 [2Y, 2X] ``P_*`` codes.
    """
    surface = np.asarray(town.surface)
    origin = np.asarray(town.origin, np.float64)
    res = float(town.resolution)
    ny, nx = surface.shape
    paint = np.zeros((2 * ny, 2 * nx), np.uint8)
    heading = np.asarray(town.lane_heading, np.float32)
    xy, yaw, width, s = _lane_samples(town)
    if len(xy):
        normal = np.stack([-np.sin(yaw), np.cos(yaw)], axis=1)  # left of travel
        for side in (1.0, -1.0):
            edge = xy + side * normal * (0.5 * width)[:, None]
            probe = xy + side * normal * (0.5 * width + _PROBE_M)[:, None]
            row, col, inside = _cells(probe, origin, res, (ny, nx))
            surf = np.full(len(xy), Surface.VOID, np.uint8)
            surf[inside] = surface[row[inside], col[inside]]
            hp = np.full(len(xy), np.nan, np.float32)
            hp[inside] = heading[row[inside], col[inside]]
            driving = surf == Surface.DRIVING
            opposite = driving & (np.cos(hp.astype(np.float64) - yaw) < 0.0)
            same = driving & (np.cos(hp.astype(np.float64) - yaw) > 0.0)
            border = np.isin(surf, (Surface.VOID, Surface.SIDEWALK, Surface.SHOULDER))
            inset = edge - side * normal * _LINE_INSET_M
            dash = (s % (2 * _DASH_M)) < _DASH_M
            marks = (
                (inset[border], P_WHITE),
                (edge[opposite], P_YELLOW),
                # a dashed line between lanes of one direction: drawn by the lane to its right
                (edge[same & dash & (side > 0)], P_WHITE),
            )
            for pts, value in marks:
                r2, c2, ok = _cells(pts, origin, res / 2, paint.shape)
                paint[r2[ok], c2[ok]] = value
    if walk is not None:
        band = np.asarray(walk) == 3  # drlth.sim.walkers.WALK_CROSSWALK
        rows, cols = np.nonzero(band)
        h = heading[rows, cols].astype(np.float64)
        ok = np.isfinite(h)
        rows, cols, h = rows[ok], cols[ok], h[ok]
        for dr in (0, 1):
            for dc in (0, 1):
                x = origin[0] + (cols + 0.25 + 0.5 * dc) * res
                y = origin[1] + (rows + 0.25 + 0.5 * dr) * res
                across = -np.sin(h) * x + np.cos(h) * y  # coordinate across the road
                bar = (across % (2 * _ZEBRA_M)) < _ZEBRA_M
                paint[2 * rows[bar] + dr, 2 * cols[bar] + dc] = P_WHITE
    drivable = np.isin(
        surface, (Surface.DRIVING, Surface.SHOULDER, Surface.PARKING, Surface.JUNCTION)
    )
    paint[~np.kron(drivable, np.ones((2, 2), bool))] = P_NONE
    return np.ascontiguousarray(paint)


def street_lights(
    material: np.ndarray, origin, res: float, spacing: float, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Lamps on the kerbs and the illuminance raster of their pools.

    One lamp per ``spacing`` square that holds kerb cells, on the kerb cell nearest the
    square's centre. A lamp lights a ground point at distance d with
    ``1 / (1 + (d / radius)^2)``, cut off at ``3 radius`` (smoothly); pools add up.

    :returns: illuminance uint8 [Y, X] (255 = 1) and the lamps' world xy [L, 2].
    """
    ny, nx = material.shape
    origin = np.asarray(origin, np.float64)
    rows, cols = np.nonzero(material == M_KERB)
    light = np.zeros((ny, nx), np.float32)
    if len(rows) == 0:
        return light.astype(np.uint8), np.zeros((0, 2))
    cell = max(1, int(round(spacing / res)))
    sq = (rows // cell) * (nx // cell + 1) + cols // cell
    centre_r = (rows // cell + 0.5) * cell
    centre_c = (cols // cell + 0.5) * cell
    dist = (rows - centre_r) ** 2 + (cols - centre_c) ** 2
    order = np.lexsort((dist, sq))
    first = order[np.r_[True, np.diff(sq[order]) != 0]]
    lamps_rc = np.stack([rows[first], cols[first]], axis=1)
    reach = int(np.ceil(3 * radius / res))
    off = np.arange(-reach, reach + 1)
    d = np.hypot(off[:, None], off[None, :]) * res
    pool = (1.0 / (1.0 + (d / radius) ** 2)) * np.clip(3.0 - d / radius, 0.0, 1.0)
    for r, c in lamps_rc:
        r0, r1 = max(r - reach, 0), min(r + reach + 1, ny)
        c0, c1 = max(c - reach, 0), min(c + reach + 1, nx)
        light[r0:r1, c0:c1] += pool[
            r0 - r + reach : r1 - r + reach, c0 - c + reach : c1 - c + reach
        ]
    lamps_xy = origin + (lamps_rc[:, ::-1] + 0.5) * res
    return np.round(np.clip(light, 0.0, 1.0) * 255).astype(np.uint8), lamps_xy


def scene_arrays(
    surface: np.ndarray,
    origin,
    resolution: float,
    *,
    block_m: float,
    street_light_spacing: float,
    street_light_radius: float,
    paint: np.ndarray | None = None,
    code: np.ndarray | None = None,
    clear: np.ndarray | None = None,
) -> SceneArrays:
    """The kernels' static rasters of one map.

    :param surface: uint8 [Y, X] ``Surface`` codes; drivable = driving, shoulder, parking,
        junction; occluder = void (as :class:`~drlth.sim.world.World` builds the FPV's).
    :param paint: uint8 [2Y, 2X] from :func:`road_paint` (None: no paint).
    :param code, clear: the FPV rig's packed codes and clearance, when it has them (else
        built here the same way).
    :raises MapError: on a malformed raster.
    """
    surface = np.asarray(surface)
    if surface.ndim != 2 or surface.size == 0 or surface.dtype != np.uint8:
        raise MapError(f"surface must be a non-empty uint8 [Y, X] raster, got {surface.dtype} "
                       f"{surface.shape}")  # fmt: skip
    if surface.max() > max(Surface):
        raise MapError(f"surface holds codes above {int(max(Surface))}: {int(surface.max())}")
    origin = np.asarray(origin, np.float64)
    if origin.shape != (2,) or not np.isfinite(origin).all():
        raise MapError(f"origin must be 2 finite numbers, got {origin!r}")
    res = float(resolution)
    if not (res > 0.0 and np.isfinite(res)):
        raise MapError(f"resolution must be a positive number, got {resolution}")
    drivable = np.isin(
        surface, (Surface.DRIVING, Surface.SHOULDER, Surface.PARKING, Surface.JUNCTION)
    )
    if code is None:
        code = pack_map(drivable, surface == Surface.VOID)
    if clear is None:
        clear = chebyshev_clearance(code)
    if code.shape != surface.shape or clear.shape != surface.shape:
        raise MapError(f"code and clearance rasters must have the surface's shape {surface.shape}")
    mat = materials(surface)
    if paint is None:
        paint = np.zeros((2 * surface.shape[0], 2 * surface.shape[1]), np.uint8)
    if paint.shape != (2 * surface.shape[0], 2 * surface.shape[1]):
        raise MapError(f"paint must have twice the surface's shape, got {paint.shape}")
    light, _ = street_lights(mat, origin, res, street_light_spacing, street_light_radius)
    ny, nx = surface.shape
    paint_cell = paint.reshape(ny, 2, nx, 2).max(axis=(1, 3))
    cell = (code & 3) | (mat << 2) | (paint_cell << 5)
    return SceneArrays(
        cell=np.ascontiguousarray(cell, np.uint8),
        code=np.ascontiguousarray(code, np.uint8),
        clear=np.ascontiguousarray(clear, np.uint8),
        material=mat,
        paint=np.ascontiguousarray(paint, np.uint8),
        light=light,
        ox=float(origin[0]),
        oy=float(origin[1]),
        res=res,
        block=max(1, int(round(block_m / res))),
    )
