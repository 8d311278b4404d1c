"""ORCA's linear programs: a Numba port of RVO2's ``linearProgram1/2/3`` (Agent.cc).

Lines are rows of a float32 [L, 4] array: direction x, y, point x, y. The feasible side of
a line is on the left of its direction. :func:`_lp2` finds the velocity closest to the
preferred one inside the max-speed disc and left of every line (the 2-D incremental
program, with :func:`_lp1` on each line it moves to); when that is infeasible,
:func:`_lp3` minimises the largest violation of the lines from ``begin`` on while keeping
the first ``n_obst`` (the obstacles') hard. Called per agent by
:func:`drlth.sim.crowd.orca.orca_env`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drlth.sim.crowd.obstacles import RVO_EPSILON

_ZERO = np.float32(0.0)
_HALF = np.float32(0.5)
_ONE = np.float32(1.0)
# flags passed to the LP and line helpers: numpy booleans, not literals (a literal True
# and False would compile each helper twice)
_TRUE = np.bool_(True)
_FALSE = np.bool_(False)


@njit(cache=True)
def _lp1(lines, line_no, radius, opt_x, opt_y, direction_opt):
    """1-D program on line ``line_no`` bounded by the earlier lines and the disc."""
    dx = lines[line_no, 0]
    dy = lines[line_no, 1]
    px = lines[line_no, 2]
    py = lines[line_no, 3]
    dot = px * dx + py * dy
    disc = dot * dot + radius * radius - (px * px + py * py)
    if disc < _ZERO:
        return False, _ZERO, _ZERO
    sq = np.sqrt(disc)
    t_left = -dot - sq
    t_right = -dot + sq
    for i in range(line_no):
        ddx = lines[i, 0]
        ddy = lines[i, 1]
        denom = dx * ddy - dy * ddx
        numer = ddx * (py - lines[i, 3]) - ddy * (px - lines[i, 2])
        if abs(denom) <= RVO_EPSILON:
            if numer < _ZERO:
                return False, _ZERO, _ZERO
            continue
        t = numer / denom
        if denom >= _ZERO:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return False, _ZERO, _ZERO
    if direction_opt:
        if opt_x * dx + opt_y * dy > _ZERO:
            return True, px + t_right * dx, py + t_right * dy
        return True, px + t_left * dx, py + t_left * dy
    t = dx * (opt_x - px) + dy * (opt_y - py)
    if t < t_left:
        return True, px + t_left * dx, py + t_left * dy
    if t > t_right:
        return True, px + t_right * dx, py + t_right * dy
    return True, px + t * dx, py + t * dy


@njit(cache=True)
def _lp2(lines, n_lines, radius, opt_x, opt_y, direction_opt):
    """2-D program; returns (index of the failing line or n_lines, x, y)."""
    if direction_opt:
        rx = opt_x * radius
        ry = opt_y * radius
    elif opt_x * opt_x + opt_y * opt_y > radius * radius:
        inv = _ONE / np.sqrt(opt_x * opt_x + opt_y * opt_y)
        rx = (opt_x * inv) * radius
        ry = (opt_y * inv) * radius
    else:
        rx = opt_x
        ry = opt_y
    for i in range(n_lines):
        if lines[i, 0] * (lines[i, 3] - ry) - lines[i, 1] * (lines[i, 2] - rx) > _ZERO:
            ok, nx, ny = _lp1(lines, i, radius, opt_x, opt_y, direction_opt)
            if not ok:
                return i, rx, ry
            rx = nx
            ry = ny
    return n_lines, rx, ry


@njit(cache=True)
def _lp3(lines, n_lines, n_obst, begin, radius, rx, ry, proj):
    """3-D fallback: minimise the worst violation of the agent lines."""
    distance = _ZERO
    for i in range(begin, n_lines):
        dix = lines[i, 0]
        diy = lines[i, 1]
        pix = lines[i, 2]
        piy = lines[i, 3]
        if dix * (piy - ry) - diy * (pix - rx) > distance:
            for k in range(n_obst):
                proj[k, 0] = lines[k, 0]
                proj[k, 1] = lines[k, 1]
                proj[k, 2] = lines[k, 2]
                proj[k, 3] = lines[k, 3]
            n_proj = n_obst
            for j in range(n_obst, i):
                djx = lines[j, 0]
                djy = lines[j, 1]
                pjx = lines[j, 2]
                pjy = lines[j, 3]
                det = dix * djy - diy * djx
                if abs(det) <= RVO_EPSILON:
                    if dix * djx + diy * djy > _ZERO:
                        continue
                    qx = _HALF * (pix + pjx)
                    qy = _HALF * (piy + pjy)
                else:
                    s = (djx * (piy - pjy) - djy * (pix - pjx)) / det
                    qx = pix + s * dix
                    qy = piy + s * diy
                ex = djx - dix
                ey = djy - diy
                inv = _ONE / np.sqrt(ex * ex + ey * ey)
                proj[n_proj, 0] = ex * inv
                proj[n_proj, 1] = ey * inv
                proj[n_proj, 2] = qx
                proj[n_proj, 3] = qy
                n_proj += 1
            fail, nx, ny = _lp2(proj, n_proj, radius, -diy, dix, _TRUE)
            if fail >= n_proj:
                rx = nx
                ry = ny
            # else: floating-point trouble; RVO2 keeps the previous result.
            distance = dix * (piy - ry) - diy * (pix - rx)
    return rx, ry
