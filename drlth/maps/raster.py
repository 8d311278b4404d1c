"""Rasterise lane strips (quads between two boundary polylines) into the town grids."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.maps.town import Surface

#: Painting priority per Surface code: a cell keeps the highest-priority surface
#: that covers it (a junction's driving area wins over a connecting road's
#: sidewalk, driving wins over shoulder, and so on).
PRIORITY = np.array([0, 4, 2, 1, 3, 5], dtype=np.int8)  # indexed by Surface code


@njit(cache=True)
def _inside(px, py, qx, qy):
    # Even-odd crossing test against the closed polygon q (4 vertices).
    inside = False
    n = qx.shape[0]
    j = n - 1
    for i in range(n):
        if (qy[i] > py) != (qy[j] > py):
            xc = qx[i] + (py - qy[i]) * (qx[j] - qx[i]) / (qy[j] - qy[i])
            if px < xc:
                inside = not inside
        j = i
    return inside


class Quads(NamedTuple):
    """The quads that :func:`paint_quads` paints."""

    vertices: np.ndarray  #: float64 [Q, 4, 2] world vertices [m] (any winding)
    codes: np.ndarray  #: uint8 [Q] Surface code per quad
    #: float32 [Q] travel direction [rad] of a directed driving quad, NaN otherwise
    headings: np.ndarray


class Canvas(NamedTuple):
    """The rasters that :func:`paint_quads` paints into, in place."""

    surface: np.ndarray  #: uint8 [Y, X]
    heading: np.ndarray  #: float32 [Y, X]
    prio: np.ndarray  #: int8 [Y, X] current priority per cell, -1 when unpainted


@njit(cache=True)
def paint_quads(quad_set, priority, origin, res, canvas):
    """Paint quads into the canvas's ``surface`` / ``heading`` in place.

    :param quad_set: :class:`Quads`.
    :param priority: int8 [6] priority per code (see :data:`PRIORITY`).
    :param origin: float64 [2]; ``res``: cell size [m].
    :param canvas: :class:`Canvas`.

    A cell is covered when its centre lies inside the quad. Among equal
    priorities the later quad wins.
    """
    quads, codes, headings = quad_set
    surface, heading, prio = canvas
    ny, nx = surface.shape
    qx = np.empty(4)
    qy = np.empty(4)
    for q in range(quads.shape[0]):
        for v in range(4):
            qx[v] = quads[q, v, 0]
            qy[v] = quads[q, v, 1]
        c0 = max(int(np.floor((qx.min() - origin[0]) / res - 0.5)), 0)
        c1 = min(int(np.ceil((qx.max() - origin[0]) / res - 0.5)), nx - 1)
        r0 = max(int(np.floor((qy.min() - origin[1]) / res - 0.5)), 0)
        r1 = min(int(np.ceil((qy.max() - origin[1]) / res - 0.5)), ny - 1)
        code = codes[q]
        p = priority[code]
        for r in range(r0, r1 + 1):
            cy = origin[1] + (r + 0.5) * res
            for c in range(c0, c1 + 1):
                if prio[r, c] > p:
                    continue
                cx = origin[0] + (c + 0.5) * res
                if _inside(cx, cy, qx, qy):
                    prio[r, c] = p
                    surface[r, c] = code
                    heading[r, c] = headings[q]


def strip_quads(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Quads [n-1, 4, 2] between two boundary polylines [n, 2] sampled at the same s."""
    return np.stack([left[:-1], left[1:], right[1:], right[:-1]], axis=1)


def rasterize(
    strips: list[tuple[np.ndarray, np.ndarray, int, float | np.ndarray]],
    origin: np.ndarray,
    res: float,
    shape: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Paint strips into fresh rasters.

    :param strips: ``(left [n, 2], right [n, 2], code, heading)`` with heading
        NaN, or an array [n-1] of per-quad travel directions [rad].
    :returns: ``surface`` uint8 [Y, X] and ``lane_heading`` float16 [Y, X].
    """
    surface = np.zeros(shape, dtype=np.uint8)
    heading = np.full(shape, np.nan, dtype=np.float32)
    prio = np.full(shape, -1, dtype=np.int8)
    if strips:
        quads = np.concatenate([strip_quads(lft, rgt) for lft, rgt, _, _ in strips])
        codes = np.concatenate(
            [np.full(len(lft) - 1, code, dtype=np.uint8) for lft, _, code, _ in strips]
        )
        heads = np.concatenate(
            [np.broadcast_to(np.asarray(h, np.float32), (len(lft) - 1,)) for lft, _, _, h in strips]
        )
        order = np.argsort(PRIORITY[codes], kind="stable")  # low priority first: fewer writes
        paint_quads(
            Quads(quads[order].astype(np.float64), codes[order], heads[order]),
            PRIORITY,
            np.asarray(origin, np.float64),
            float(res),
            Canvas(surface, heading, prio),
        )
    heading[surface != Surface.DRIVING] = np.nan
    return surface, heading.astype(np.float16)
