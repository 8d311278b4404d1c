"""Pinhole camera -> FPV mask: 1 = the pixel's ray hits visible free drivable ground.

Camera model (robot frame x forward, y left, z up): optical centre at
``(camera_x, camera_y, camera_height)`` (default: the front edge of the 2.2 m
robot, 1.2 m high), looking forward, pitched down by ``p`` (10 deg). Camera
axes: right ``(0, -1, 0)``, down ``(-sin p, 0, -cos p)``, forward
``(cos p, 0, -sin p)``. Focal length ``f = (W / 2) / tan(hfov / 2)`` with
square pixels and the principal point at the image centre; pixel (v, u) (row 0
at the top) looks along

.. math:: D = a\\,\\mathrm{right} + b\\,\\mathrm{down} + \\mathrm{forward},\\quad
          a = (u + 0.5 - W/2) / f,\\; b = (v + 0.5 - H/2) / f.

Its ground point is at ray parameter ``t_g = h / (-D_z)`` (only when
``D_z < 0`` and the horizontal distance ``s`` is within ``camera_range``).

A pixel is 1 when its ground point lies on a drivable, non-occluder map cell,
no occluder cell (a building, infinitely tall) lies between the camera and the
ground point (tested against ``camera_occluder_rays`` horizontal rays, the one
nearest the pixel's azimuth), and no agent is hit first: a disc is a vertical
cylinder and a box a vertical prism of its height. The segment
``t in [0, t_g]`` hits an agent whose horizontal footprint spans
``[t_in, t_out]`` iff ``max(t_in, 0, t_h) <= min(t_out, t_g)`` with
``t_h = (h - height) / (-D_z)`` the parameter where the ray descends to the
agent's top. Agents are splatted: the image bounding box of the agent's
bounding prism bounds the pixels tested.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.sim.sensors.lidar import slab_2d
from drlth.sim.sensors.noise import draw, stream_key
from drlth.sim.sensors.raster import (
    GroundPoints,
    Ray,
    mark_free_ground,
    trace_occluders,
    trace_occluders4,
)

# random streams: int64 values, not literals (one compile of stream_key for all streams)
STREAM_CAM_MISS = np.int64(1)
STREAM_CAM_FLIP = np.int64(2)


class CameraTables(NamedTuple):
    """Per-pixel constants, flattened row-major over [H, W], and the camera's mount (what
    :func:`fpv_render` takes), read only."""

    valid: np.ndarray
    """uint8 [H*W] 1 where the ray meets the ground within range"""
    dx: np.ndarray
    """float64 [H*W] ray direction, robot frame (not normalised)"""
    dy: np.ndarray
    dz: np.ndarray
    gx: np.ndarray
    """float64 [H*W] ground point, robot frame (from the robot centre) [m]; 0 where not valid"""
    gy: np.ndarray
    tg: np.ndarray
    """float64 [H*W] ray parameter of the ground point"""
    s: np.ndarray
    """float64 [H*W] horizontal distance camera -> ground point [m]"""
    ray: np.ndarray
    """int32 [H*W] index of the nearest occluder ray"""
    pix: np.ndarray
    """int32 [N] flat indices of the valid pixels (the only ones that can be 1)"""
    pix_gx: np.ndarray
    """float64 [N] ``gx`` of the valid pixels (contiguous: the render streams through them)"""
    pix_gy: np.ndarray
    """float64 [N] ``gy`` of the valid pixels"""
    pix_s: np.ndarray
    """float64 [N] ``s`` of the valid pixels"""
    pix_ray: np.ndarray
    """int32 [N] ``ray`` of the valid pixels"""
    ray_c: np.ndarray
    """float64 [K] robot-frame directions of the occluder rays"""
    ray_s: np.ndarray
    focal: float
    """focal length [pixels]"""
    pitch: float
    """[rad] downward tilt"""
    cam_x: float
    """[m] optical centre, robot frame (``camera_x``)"""
    cam_y: float
    """[m] (``camera_y``)"""
    cam_h: float
    """[m] (``camera_height``)"""
    max_range: float
    """[m] ``camera_range``"""


def camera_tables(
    width: int,
    height: int,
    hfov_deg: float,
    pitch_deg: float,
    cam_x: float,
    cam_y: float,
    cam_height: float,
    max_range: float,
    rays: int,
) -> CameraTables:
    """Precompute the per-pixel ray, ground point and occluder-ray tables."""
    f = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
    p = math.radians(pitch_deg)
    u = np.arange(width, dtype=np.float64)
    v = np.arange(height, dtype=np.float64)
    a = np.tile((u + 0.5 - width / 2) / f, height)  # [H*W]
    b = np.repeat((v + 0.5 - height / 2) / f, width)  # [H*W]
    dx = math.cos(p) - b * math.sin(p)
    dy = -a
    dz = -b * math.cos(p) - math.sin(p)
    down = dz < -1e-12
    tg = np.where(down, cam_height / np.where(down, -dz, 1.0), 0.0)
    s = tg * np.hypot(dx, dy)
    valid = down & (s <= max_range)
    gx = np.where(valid, cam_x + tg * dx, 0.0)
    gy = np.where(valid, cam_y + tg * dy, 0.0)
    az = np.arctan2(dy, dx)
    amax = float(np.abs(az[valid]).max()) if valid.any() else 0.0
    ray_a = np.linspace(-amax, amax, rays) if rays > 1 else np.zeros(1)
    step = (2 * amax / (rays - 1)) if rays > 1 and amax > 0 else 1.0
    ray = np.clip(np.rint((az + amax) / step), 0, rays - 1).astype(np.int32)
    s = np.where(valid, s, 0.0)
    pix = np.flatnonzero(valid).astype(np.int32)
    return CameraTables(
        valid=valid.astype(np.uint8),
        dx=dx,
        dy=dy,
        dz=dz,
        gx=gx,
        gy=gy,
        tg=np.where(valid, tg, 0.0),
        s=s,
        ray=ray,
        pix=pix,
        pix_gx=np.ascontiguousarray(gx[pix]),
        pix_gy=np.ascontiguousarray(gy[pix]),
        pix_s=np.ascontiguousarray(s[pix]),
        pix_ray=np.ascontiguousarray(ray[pix]),
        ray_c=np.cos(ray_a),
        ray_s=np.sin(ray_a),
        focal=f,
        pitch=p,
        cam_x=float(cam_x),
        cam_y=float(cam_y),
        cam_h=float(cam_height),
        max_range=float(max_range),
    )


@njit(cache=True)
def fpv_render(pose, discs, boxes, tab, grid, occ, cells, out):
    """FPV mask of one environment (clean), written into ``out``.

    :param pose: float64 [3] robot x, y [m], yaw [rad] (world frame).
    :param discs: [Md, 4]; boxes: [Mb, 6].
    :param tab: :class:`CameraTables` from :func:`camera_tables` (the per-pixel tables,
        the valid pixels, the occluder rays and the mount).
    :param grid: :class:`~drlth.sim.sensors.raster.SensorMap`.
    :param occ: float64 [K] scratch: distance to the first occluder per ray [m].
    :param cells: int32 [2, >= N] scratch: map column and row of each valid pixel.
    :param out: uint8 [H, W].
    """
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    cam_x = tab.cam_x
    cam_y = tab.cam_y
    cam_h = tab.cam_h
    max_range = tab.max_range
    focal = tab.focal
    tdx = tab.dx
    tdy = tab.dy
    tdz = tab.dz
    ttg = tab.tg
    ray_c = tab.ray_c
    ray_s = tab.ray_s
    clear = grid.clear
    ox = grid.ox
    oy = grid.oy
    res = grid.res
    hh, ww = out.shape
    c = math.cos(yaw)
    s = math.sin(yaw)
    inv = 1.0 / res
    # camera position, world frame and grid units
    cwx = x + c * cam_x - s * cam_y
    cwy = y + s * cam_x + c * cam_y
    gx0 = (cwx - ox) * inv
    gy0 = (cwy - oy) * inv
    tmax = max_range * inv
    nk = ray_c.shape[0]
    n4 = nk - nk % 4
    for k in range(0, n4, 4):  # 4 rays at a time in lockstep (see trace_occluders4)
        t0, t1, t2, t3 = trace_occluders4(
            gx0, gy0,
            Ray(c * ray_c[k] - s * ray_s[k], s * ray_c[k] + c * ray_s[k], tmax),
            Ray(c * ray_c[k + 1] - s * ray_s[k + 1], s * ray_c[k + 1] + c * ray_s[k + 1], tmax),
            Ray(c * ray_c[k + 2] - s * ray_s[k + 2], s * ray_c[k + 2] + c * ray_s[k + 2], tmax),
            Ray(c * ray_c[k + 3] - s * ray_s[k + 3], s * ray_c[k + 3] + c * ray_s[k + 3], tmax),
            clear,
        )  # fmt: skip
        occ[k] = t0 * res
        occ[k + 1] = t1 * res
        occ[k + 2] = t2 * res
        occ[k + 3] = t3 * res
    for k in range(n4, nk):
        wdx = c * ray_c[k] - s * ray_s[k]
        wdy = s * ray_c[k] + c * ray_s[k]
        occ[k] = trace_occluders(gx0, gy0, wdx, wdy, tmax, clear) * res
    out[:] = 0
    flat = out.reshape(out.size)  # a view: pixel p is flat[p] (no integer division per pixel)
    ground = GroundPoints(tab.pix_gx, tab.pix_gy, tab.pix_s, tab.pix_ray, tab.pix)
    mark_free_ground(pose, ground, occ, grid, cells, flat)
    cp = math.cos(tab.pitch)
    sp = math.sin(tab.pitch)
    view = CameraView(cam_h, cp, sp, focal, ww, hh)
    for i in range(discs.shape[0]):
        r = float(discs[i, 2])
        if r <= 0.0:
            continue
        wx = float(discs[i, 0]) - x
        wy = float(discs[i, 1]) - y
        qx = c * wx + s * wy - cam_x
        qy = -s * wx + c * wy - cam_y
        if math.sqrt(qx * qx + qy * qy) - r > max_range:
            continue
        hgt = float(discs[i, 3])
        # float64 half-extents, as for the boxes (one compile of _bbox; exact: they are
        # only added to the float64 centre)
        rr = np.float64(r)
        u0, u1, v0, v1 = _bbox(Prism(qx, qy, rr, rr, hgt), view)
        for vv in range(v0, v1 + 1):
            for uu in range(u0, u1 + 1):
                if out[vv, uu] == 0:
                    continue
                p = vv * ww + uu
                ddx = tdx[p]
                ddy = tdy[p]
                qa = ddx * ddx + ddy * ddy
                qb = ddx * qx + ddy * qy
                qc = qx * qx + qy * qy - r * r
                disc = qb * qb - qa * qc
                if disc < 0.0:
                    continue
                sq = math.sqrt(disc)
                t0 = (qb - sq) / qa
                t1 = (qb + sq) / qa
                th = (cam_h - hgt) / (-tdz[p])
                if max(t0, 0.0, th) <= min(t1, ttg[p]):
                    out[vv, uu] = 0
    for i in range(boxes.shape[0]):
        hl = float(boxes[i, 3])
        if hl <= 0.0:
            continue
        hw = float(boxes[i, 4])
        wx = float(boxes[i, 0]) - x
        wy = float(boxes[i, 1]) - y
        qx = c * wx + s * wy - cam_x
        qy = -s * wx + c * wy - cam_y
        if math.sqrt(qx * qx + qy * qy) - math.sqrt(hl * hl + hw * hw) > max_range:
            continue
        psi = float(boxes[i, 2]) - yaw
        cb = math.cos(psi)
        sb = math.sin(psi)
        ex = abs(hl * cb) + abs(hw * sb)
        ey = abs(hl * sb) + abs(hw * cb)
        hgt = float(boxes[i, 5])
        u0, u1, v0, v1 = _bbox(Prism(qx, qy, ex, ey, hgt), view)
        # camera in the box frame
        lx = -(cb * qx + sb * qy)
        ly = -(-sb * qx + cb * qy)
        for vv in range(v0, v1 + 1):
            for uu in range(u0, u1 + 1):
                if out[vv, uu] == 0:
                    continue
                p = vv * ww + uu
                ldx = cb * tdx[p] + sb * tdy[p]
                ldy = -sb * tdx[p] + cb * tdy[p]
                t0, t1 = slab_2d(lx, ly, ldx, ldy, hl, hw)
                if t0 > t1:
                    continue
                th = (cam_h - hgt) / (-tdz[p])
                if max(t0, 0.0, th) <= min(t1, ttg[p]):
                    out[vv, uu] = 0


class Prism(NamedTuple):
    """An agent's bounding prism [qx +- ex] x [qy +- ey] x [0, hgt] relative to the camera
    (robot axes, float64), as :func:`_bbox` projects it."""

    qx: float  #: centre, forward of the camera [m]
    qy: float  #: centre, left of the camera [m]
    ex: float  #: half-extent along x [m]
    ey: float  #: half-extent along y [m]
    hgt: float  #: height above the ground [m]


class CameraView(NamedTuple):
    """The camera's mount and image, as :func:`_bbox` and :func:`_corner` see them (built
    once per frame by :func:`fpv_render`)."""

    cam_h: float  #: height of the optical centre [m]
    cp: float  #: cos of the pitch
    sp: float  #: sin of the pitch
    focal: float  #: focal length [px]
    ww: int  #: image width W [px]
    hh: int  #: image height H [px]


@njit(cache=True)
def _corner(k, prism, view):
    """Camera-frame (xc, yc, zc) of corner ``k`` (bits: x, y, z) of ``prism`` (a
    :class:`Prism`) seen by ``view`` (a :class:`CameraView`)."""
    qx, qy, ex, ey, hgt = prism
    cam_h, cp, sp = view.cam_h, view.cp, view.sp
    px = qx + (ex if k & 1 else -ex)
    py = qy + (ey if k & 2 else -ey)
    pz = (hgt if k & 4 else 0.0) - cam_h
    return -py, -px * sp - pz * cp, px * cp - pz * sp


_NEAR = 1e-3  # [m] near plane: only a body touching the lens lies in front of it


@njit(cache=True)
def _bbox(prism, view):
    """Pixel bounding box (u0, u1, v0, v1) of ``prism`` (a :class:`Prism`) in the image of
    ``view`` (a :class:`CameraView`).

    Coordinates relative to the camera (robot axes). The prism is clipped at
    the near plane: corners behind it are replaced by the points where the
    prism's edges cross it, so a body beside the camera only widens the box
    towards its own side. Empty (u0 > u1) when the body is behind the camera.
    """
    focal, ww, hh = view.focal, view.ww, view.hh
    umin = 1e300
    umax = -1e300
    vmin = 1e300
    vmax = -1e300
    n_front = 0
    for k in range(8):
        xc, yc, zc = _corner(k, prism, view)
        if zc >= _NEAR:
            n_front += 1
            u = focal * xc / zc
            v = focal * yc / zc
            umin = min(umin, u)
            umax = max(umax, u)
            vmin = min(vmin, v)
            vmax = max(vmax, v)
    if n_front == 0:
        return 1, 0, 1, 0
    if n_front < 8:
        for k in range(8):
            xa, ya, za = _corner(k, prism, view)
            for bit in (1, 2, 4):
                m = k ^ bit
                if m < k:
                    continue
                xb, yb, zb = _corner(m, prism, view)
                if (za >= _NEAR) == (zb >= _NEAR):
                    continue
                lam = (za - _NEAR) / (za - zb)
                u = focal * (xa + lam * (xb - xa)) / _NEAR
                v = focal * (ya + lam * (yb - ya)) / _NEAR
                umin = min(umin, u)
                umax = max(umax, u)
                vmin = min(vmin, v)
                vmax = max(vmax, v)
    cu = ww / 2
    cv = hh / 2
    u0 = int(max(math.floor(umin + cu) - 1, 0.0))
    u1 = int(min(math.floor(umax + cu) + 1, ww - 1.0))
    v0 = int(max(math.floor(vmin + cv) - 1, 0.0))
    v1 = int(min(math.floor(vmax + cv) + 1, hh - 1.0))
    return u0, u1, v0, v1


@njit(cache=True)
def fpv_weather(out, pix, p_miss, any_miss, flip, seed, step):
    """Camera perception errors: distance-dependent misses, then label flips.

    :param pix: int32 [N] valid pixels (the only ones that can be 1).
    :param p_miss: float64 [H*W] miss probability of each pixel for this weather
        (precomputed from its ground distance, see ``config.camera_miss_probability``).
    :param any_miss: whether any ``p_miss`` is > 0 (if not, no pixel can miss).
    """
    hh, ww = out.shape
    key = stream_key(seed, step, STREAM_CAM_MISS)
    flat = out.reshape(out.size)
    for q in range(pix.shape[0] if any_miss else 0):
        p = pix[q]
        pm = p_miss[p]
        if pm > 0.0 and flat[p] == 1 and draw(key, np.int64(p)) < pm:
            flat[p] = 0
    if flip > 0.0:
        key = stream_key(seed, step, STREAM_CAM_FLIP)
        for p in range(hh * ww):
            if draw(key, p) < flip:
                flat[p] = 1 - flat[p]
