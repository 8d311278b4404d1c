"""2-D LiDAR raycast: exact ray/disc, ray/oriented-box and ray/occluder-cell hits.

Beams start at the robot centre; beam ``k`` points at ``2 pi k / R`` from the
robot heading, counter-clockwise. Agents are splatted: each disc or box visits
only the beams inside its angular extent (widened by one beam each side) and
computes the exact intersection there, so the cost grows with the agents'
angular size, not with R x M. Occluder cells (buildings) are traced per beam
with :func:`drlth.sim.sensors.raster.trace_occluders`, only up to the nearest
agent hit. A robot centre inside an obstacle gives range 0 on every beam.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.sim.sensors.config import P_DROPOUT, P_SPUR_MAX, P_SPUR_MIN, P_SPURIOUS
from drlth.sim.sensors.noise import draw, stream_key
from drlth.sim.sensors.raster import Ray, trace_occluders, trace_occluders4

_TWO_PI = 2.0 * math.pi


class LidarBeams(NamedTuple):
    """The LiDAR's beams (:func:`lidar_beams`), read only."""

    dir_c: np.ndarray
    """float64 [R] robot-frame beam directions (cosine)"""
    dir_s: np.ndarray
    """float64 [R] (sine)"""
    max_range: float
    """[m] range reported when nothing is hit"""


def beam_directions(beams: int) -> tuple[np.ndarray, np.ndarray]:
    """Robot-frame unit directions of the beams: cos, sin float64 [R] each."""
    a = np.arange(beams, dtype=np.float64) * (_TWO_PI / beams)
    return np.cos(a), np.sin(a)


def lidar_beams(beams: int, max_range: float) -> LidarBeams:
    """The :class:`LidarBeams` of ``beams`` beams reaching ``max_range`` [m]."""
    dir_c, dir_s = beam_directions(beams)
    return LidarBeams(dir_c=dir_c, dir_s=dir_s, max_range=float(max_range))


@njit(cache=True)
def _wrap(a):
    """Angle to [-pi, pi)."""
    return (a + math.pi) % _TWO_PI - math.pi


@njit(cache=True)
def slab_2d(ox, oy, dx, dy, hl, hw):
    """Entry/exit parameters of the ray o + t d through the box |x| <= hl, |y| <= hw.

    :returns: (t0, t1); the ray misses when t0 > t1.
    """
    t0 = -1e300
    t1 = 1e300
    if dx != 0.0:
        a = (-hl - ox) / dx
        b = (hl - ox) / dx
        t0 = max(t0, min(a, b))
        t1 = min(t1, max(a, b))
    elif abs(ox) > hl:
        return 1.0, -1.0
    if dy != 0.0:
        a = (-hw - oy) / dy
        b = (hw - oy) / dy
        t0 = max(t0, min(a, b))
        t1 = min(t1, max(a, b))
    elif abs(oy) > hw:
        return 1.0, -1.0
    return t0, t1


@njit(cache=True)
def lidar_scan(pose, discs, boxes, beams, grid, out):
    """Ranges of one environment, written into ``out``.

    :param pose: float64 [3] robot x, y [m], yaw [rad] (world frame).
    :param discs: [Md, 4] x, y, radius, height (radius 0 = empty slot).
    :param boxes: [Mb, 6] cx, cy, yaw, half-length, half-width, height (half-length 0 = empty).
    :param beams: :class:`LidarBeams`.
    :param grid: :class:`~drlth.sim.sensors.raster.SensorMap` (its clearance and raster).
    :param out: float32 [R] ranges [m].
    """
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    dir_c = beams.dir_c
    dir_s = beams.dir_s
    max_range = beams.max_range
    clear = grid.clear
    ox = grid.ox
    oy = grid.oy
    res = grid.res
    nb = dir_c.shape[0]
    dth = _TWO_PI / nb
    c = math.cos(yaw)
    s = math.sin(yaw)
    for k in range(nb):
        out[k] = max_range
    # discs
    for i in range(discs.shape[0]):
        r = float(discs[i, 2])
        if r <= 0.0:
            continue
        wx = float(discs[i, 0]) - x
        wy = float(discs[i, 1]) - y
        rx = c * wx + s * wy
        ry = -s * wx + c * wy
        d2 = rx * rx + ry * ry
        if d2 <= r * r:
            for k in range(nb):
                out[k] = 0.0
            return
        d = math.sqrt(d2)
        if d - r >= max_range:
            continue
        phi = math.atan2(ry, rx)
        half = math.asin(min(r / d, 1.0))
        k0 = int(math.floor((phi - half) / dth)) - 1
        k1 = int(math.ceil((phi + half) / dth)) + 1
        cc = d2 - r * r
        for kk in range(k0, k1 + 1):
            k = kk % nb
            b = dir_c[k] * rx + dir_s[k] * ry
            if b <= 0.0:
                continue
            disc = b * b - cc
            if disc < 0.0:
                continue
            t = b - math.sqrt(disc)
            if t < out[k]:
                out[k] = t
    # oriented boxes
    for i in range(boxes.shape[0]):
        hl = float(boxes[i, 3])
        if hl <= 0.0:
            continue
        hw = float(boxes[i, 4])
        wx = float(boxes[i, 0]) - x
        wy = float(boxes[i, 1]) - y
        rx = c * wx + s * wy
        ry = -s * wx + c * wy
        d = math.sqrt(rx * rx + ry * ry)
        if d - math.sqrt(hl * hl + hw * hw) >= max_range:
            continue
        psi = float(boxes[i, 2]) - yaw
        cp = math.cos(psi)
        sp = math.sin(psi)
        # robot centre in the box frame
        lx = -(cp * rx + sp * ry)
        ly = -(-sp * rx + cp * ry)
        if abs(lx) <= hl and abs(ly) <= hw:
            for k in range(nb):
                out[k] = 0.0
            return
        phi = math.atan2(ry, rx)
        lo = 1e9
        hi = -1e9
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                qx = rx + sx * hl * cp - sy * hw * sp
                qy = ry + sx * hl * sp + sy * hw * cp
                a = _wrap(math.atan2(qy, qx) - phi)
                lo = min(lo, a)
                hi = max(hi, a)
        k0 = int(math.floor((phi + lo) / dth)) - 1
        k1 = int(math.ceil((phi + hi) / dth)) + 1
        for kk in range(k0, k1 + 1):
            k = kk % nb
            ldx = cp * dir_c[k] + sp * dir_s[k]
            ldy = -sp * dir_c[k] + cp * dir_s[k]
            t0, t1 = slab_2d(lx, ly, ldx, ldy, hl, hw)
            if t0 <= t1 and t0 >= 0.0 and t0 < out[k]:
                out[k] = t0
    # occluder cells, only up to the nearest agent return
    gx = (x - ox) / res
    gy = (y - oy) / res
    # 4 beams at a time in lockstep (same results as one by one, see trace_occluders4)
    n4 = nb - nb % 4
    for k in range(0, n4, 4):
        m0 = out[k] / res
        m1 = out[k + 1] / res
        m2 = out[k + 2] / res
        m3 = out[k + 3] / res
        t0, t1, t2, t3 = trace_occluders4(
            gx, gy,
            Ray(c * dir_c[k] - s * dir_s[k], s * dir_c[k] + c * dir_s[k], m0),
            Ray(c * dir_c[k + 1] - s * dir_s[k + 1], s * dir_c[k + 1] + c * dir_s[k + 1], m1),
            Ray(c * dir_c[k + 2] - s * dir_s[k + 2], s * dir_c[k + 2] + c * dir_s[k + 2], m2),
            Ray(c * dir_c[k + 3] - s * dir_s[k + 3], s * dir_c[k + 3] + c * dir_s[k + 3], m3),
            clear,
        )  # fmt: skip
        # a beam with tmax <= 0 returns tmax: never written, as it is never traced alone
        if t0 < m0:
            out[k] = t0 * res
        if t1 < m1:
            out[k + 1] = t1 * res
        if t2 < m2:
            out[k + 2] = t2 * res
        if t3 < m3:
            out[k + 3] = t3 * res
    for k in range(n4, nb):
        wdx = c * dir_c[k] - s * dir_s[k]
        wdy = s * dir_c[k] + c * dir_s[k]
        tmax = out[k] / res
        if tmax <= 0.0:
            continue
        t = trace_occluders(gx, gy, wdx, wdy, tmax, clear)
        if t < tmax:
            out[k] = t * res


# random streams: int64 values, not literals (one compile of stream_key for all streams)
STREAM_DROPOUT = np.int64(3)
STREAM_SPURIOUS = np.int64(4)
STREAM_SPURIOUS_DIST = np.int64(5)


@njit(cache=True)
def lidar_weather(ranges, vis, max_range, wpar, seed, step):
    """Rain / fog LiDAR errors on one scan; fills the BEV visibility ``vis``.

    A dropped beam (probability ``dropout``) reports ``max_range`` and sees nothing
    (``vis = 0``); a spurious near return (probability ``spurious``) at
    ``d ~ U[spur_min, spur_max]`` replaces a farther true return in both.

    :param ranges: float32 [R] ranges [m], modified in place.
    :param vis: float32 [R] output: range up to which the BEV sees along each beam [m].
    :param wpar: float64 [N_WEATHER_PARAMS] the weather's row of
        :func:`~drlth.sim.sensors.config.weather_table` (``P_DROPOUT``, ``P_SPURIOUS``,
        ``P_SPUR_MIN``, ``P_SPUR_MAX`` are read).
    """
    dropout = wpar[P_DROPOUT]
    spurious = wpar[P_SPURIOUS]
    spur_min = wpar[P_SPUR_MIN]
    spur_max = wpar[P_SPUR_MAX]
    kd = stream_key(seed, step, STREAM_DROPOUT)
    ks = stream_key(seed, step, STREAM_SPURIOUS)
    kr = stream_key(seed, step, STREAM_SPURIOUS_DIST)
    for k in range(ranges.shape[0]):
        r = ranges[k]
        if dropout > 0.0 and draw(kd, k) < dropout:
            ranges[k] = max_range
            vis[k] = 0.0
            continue
        if spurious > 0.0 and draw(ks, k) < spurious:
            d = spur_min + (spur_max - spur_min) * draw(kr, k)
            if d < r:
                r = d
                ranges[k] = d
        vis[k] = r
