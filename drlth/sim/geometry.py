"""Exact 2-D geometry of the robot footprint against discs, oriented boxes and the road edge.

All functions are Numba kernels on float32/float64 scalars; they are the single
source of collision truth for the world step, the reward and the tests.
The robot is an oriented rectangle (DESIGN.md section 4: 2.2 m x 1.5 m).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

#: Collision classes, as reported in ``info["collision"]``.
COLLISION_CLASSES = ("", "pedestrian", "cyclist", "vehicle", "static", "offroad")
NO_COLLISION, HIT_PEDESTRIAN, HIT_CYCLIST, HIT_VEHICLE, HIT_STATIC, HIT_OFFROAD = range(6)


@njit(cache=True)
def disc_box_distance(
    px: float, py: float, r: float, cx: float, cy: float, yaw: float, hl: float, hw: float
) -> float:
    """Signed surface distance between a disc (centre px, py, radius r) and an oriented box.

    The box has centre (cx, cy), heading ``yaw`` and half extents (hl, hw) [m].
    Negative when they overlap (then the value is a lower bound of the
    penetration depth: exact outside the box, ``-r`` or less inside).
    """
    c = math.cos(yaw)
    s = math.sin(yaw)
    dx = px - cx
    dy = py - cy
    lx = c * dx + s * dy  # disc centre in the box frame
    ly = -s * dx + c * dy
    qx = min(max(lx, -hl), hl)
    qy = min(max(ly, -hw), hw)
    ex = lx - qx
    ey = ly - qy
    d = math.sqrt(ex * ex + ey * ey)
    if d > 0.0:
        return d - r
    # centre inside the box: distance to the nearest side, negative
    return -min(hl - abs(lx), hw - abs(ly)) - r


class OrientedBox(NamedTuple):
    """An oriented box, the scalars as the caller has them (float32 or float64: the
    kernels compute in the types of its fields)."""

    cx: float  #: centre x [m]
    cy: float  #: centre y [m]
    yaw: float  #: heading [rad]
    hl: float  #: half-length [m]
    hw: float  #: half-width [m]


@njit(cache=True)
def _project(cx, cy, c, s, hl, hw, ax, ay):
    # half-width of a box's projection on the unit axis (ax, ay), and its centre
    centre = cx * ax + cy * ay
    half = hl * abs(c * ax + s * ay) + hw * abs(-s * ax + c * ay)
    return centre, half


@njit(cache=True)
def box_box_overlap(a: OrientedBox, b: OrientedBox) -> bool:
    """True when the oriented boxes ``a`` and ``b`` (:class:`OrientedBox`) overlap
    (separating-axis theorem, touching counts as no)."""
    ax, ay, ayaw, ahl, ahw = a
    bx, by, byaw, bhl, bhw = b
    ca = math.cos(ayaw)
    sa = math.sin(ayaw)
    cb = math.cos(byaw)
    sb = math.sin(byaw)
    for k in range(4):
        if k == 0:
            ux, uy = ca, sa
        elif k == 1:
            ux, uy = -sa, ca
        elif k == 2:
            ux, uy = cb, sb
        else:
            ux, uy = -sb, cb
        c1, h1 = _project(ax, ay, ca, sa, ahl, ahw, ux, uy)
        c2, h2 = _project(bx, by, cb, sb, bhl, bhw, ux, uy)
        if abs(c1 - c2) >= h1 + h2:
            return False
    return True


@njit(cache=True)
def box_off_grid(
    box: OrientedBox, allowed: np.ndarray, ox: float, oy: float, res: float, spacing: float
) -> bool:
    """True when any point of the perimeter of ``box`` (an :class:`OrientedBox`) lies on a
    cell where ``allowed`` is 0 (a raster of origin (ox, oy) and cell side ``res`` [m]).

    The perimeter is sampled every ``spacing`` metres (corners included), which
    is exact for a raster of resolution ``res`` when ``spacing <= res``.
    Points outside the raster count as not allowed.
    """
    cx, cy, yaw, hl, hw = box
    c = math.cos(yaw)
    s = math.sin(yaw)
    ny, nx = allowed.shape
    for side in range(4):
        if side == 0:
            x0, y0, x1, y1 = -hl, -hw, hl, -hw
        elif side == 1:
            x0, y0, x1, y1 = hl, -hw, hl, hw
        elif side == 2:
            x0, y0, x1, y1 = hl, hw, -hl, hw
        else:
            x0, y0, x1, y1 = -hl, hw, -hl, -hw
        length = math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2)
        n = int(math.ceil(length / spacing))
        for i in range(n):
            t = i / n
            lx = x0 + t * (x1 - x0)
            ly = y0 + t * (y1 - y0)
            wx = cx + c * lx - s * ly
            wy = cy + s * lx + c * ly
            col = int(math.floor((wx - ox) / res))
            row = int(math.floor((wy - oy) / res))
            if row < 0 or col < 0 or row >= ny or col >= nx:
                return True
            if allowed[row, col] == 0:
                return True
    return False


@njit(cache=True)
def point_allowed(
    x: float, y: float, allowed: np.ndarray, ox: float, oy: float, res: float
) -> bool:
    """True when the world point lies on a raster cell where ``allowed`` is non-zero."""
    col = int(math.floor((x - ox) / res))
    row = int(math.floor((y - oy) / res))
    ny, nx = allowed.shape
    if row < 0 or col < 0 or row >= ny or col >= nx:
        return False
    return allowed[row, col] != 0


@njit(cache=True)
def point_walkable(
    x: float, y: float, levels: np.ndarray, ox: float, oy: float, res: float, perm: int
) -> bool:
    """True when the world point lies on a cell of walk level 1..``perm`` (``levels`` as
    :func:`drlth.sim.walkers.walk_levels` codes them; 0 = not walkable). ``perm`` 3 (or
    more) allows every walkable cell, so it equals :func:`point_allowed`."""
    col = int(math.floor((x - ox) / res))
    row = int(math.floor((y - oy) / res))
    ny, nx = levels.shape
    if row < 0 or col < 0 or row >= ny or col >= nx:
        return False
    lv = levels[row, col]
    return lv != 0 and lv <= perm


# unit vectors of the 8 rim samples of disc_allowed (k * 45 deg), computed once
_RIM_C = np.array([math.cos(k * (math.pi / 4.0)) for k in range(8)])
_RIM_S = np.array([math.sin(k * (math.pi / 4.0)) for k in range(8)])


@njit(cache=True)
def disc_allowed(
    x: float, y: float, r: float, allowed: np.ndarray, ox: float, oy: float, res: float
) -> bool:
    """True when the centre and 8 points of the rim of a disc lie on allowed cells."""
    if not point_allowed(x, y, allowed, ox, oy, res):
        return False
    for k in range(8):
        if not point_allowed(x + r * _RIM_C[k], y + r * _RIM_S[k], allowed, ox, oy, res):
            return False
    return True


@njit(cache=True)
def disc_walkable(
    x: float, y: float, r: float, levels: np.ndarray, ox: float, oy: float, res: float, perm: int
) -> bool:
    """:func:`disc_allowed` on the cells of walk level 1..``perm``."""
    if not point_walkable(x, y, levels, ox, oy, res, perm):
        return False
    for k in range(8):
        if not point_walkable(x + r * _RIM_C[k], y + r * _RIM_S[k], levels, ox, oy, res, perm):
            return False
    return True
