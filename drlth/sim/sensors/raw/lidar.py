"""A VLP-16-like spinning LiDAR: an organised, labelled point cloud of one environment.

**Geometry.** ``R`` rings (16) at elevations evenly spaced over ``[-15, +15]`` deg, ``C``
columns (1800, 0.2 deg) from straight ahead counter-clockwise, from the optical centre at
``(mount_x, 0, mount_height)`` in the robot frame. The scene is the camera's (2.5-D: flat
ground, vertical extrusions; :mod:`.camera`), so a beam of elevation ``e`` and azimuth
``phi`` at horizontal distance d is at height ``h + d tan e``, and all that a column's
beams can meet lies on the column's one horizontal ray:

* walls: the void cells, traced once per column up to the range
  (:func:`~drlth.sim.sensors.raster.trace_occluders4`); a beam meets the wall when it is
  below the wall's top there, else it passes over it into the sky (walls behind are not
  looked for, as in the camera);
* agents: a cylinder or prism footprint gives the horizontal entry and exit ``[t0, t1]``
  once per column (splatted over the columns the agent spans); a ring meets it at the first
  ``d`` in ``[t0, t1]`` where ``0 <= h + d tan e <= height``;
* the ground: ring ``e < 0`` at ``d_g = h / tan(-e)``, the same for every column.

That is the 2-D column ray cast: one horizontal trace and one footprint test per column
and object, shared by the 16 rings, and a few comparisons per point.

**Output** (robot frame, x forward, y left, z up from the ground): ``points [R, C, 4]``
float32 ``x, y, z, intensity`` (a no-return point is all zeros) and ``labels [R, C]`` uint8
:class:`~drlth.sim.sensors.raw.config.SceneClass`: ground points take the class of their
map cell (``DRIVABLE`` on a drivable cell, ``GROUND`` elsewhere), others the class of what
they hit, ``NONE`` where there is no return, ``NOISE`` for a spurious rain return.
Intensity is the material's reflectivity times ``0.35 + 0.65 cos(incidence)`` (asphalt
0.12, paint 0.55 on a cell holding paint, sidewalk 0.3, other ground 0.25, walls 0.2-0.5,
barriers 0.8, agents by colour; wet ground reflects 40 % less, fog dims with range). A
beam reports a return only within ``[min_range, max_range]`` of slant range, plus a
uniform range error of half-width ``range_noise`` (moved along the beam; the label is the
true hit's). Weather: :mod:`.weather`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.sim.sensors.lidar import slab_2d
from drlth.sim.sensors.noise import draw, stream_key
from drlth.sim.sensors.raster import Ray, cell_index, trace_occluders4
from drlth.sim.sensors.raw.appearance import (
    A_LIDAR_RANGE,
    A_WEATHER,
    A_WET,
    STREAM_LIDAR_NOISE,
    block_info,
    instance_colour,
)
from drlth.sim.sensors.raw.config import RawLidarConfig, SceneClass
from drlth.sim.sensors.raw.scene import M_KERB, M_SIDEWALK
from drlth.sim.sensors.raw.weather import lidar_point_weather, lidar_weather_keys

_INF = 1e300
_TWO_PI = 2.0 * math.pi
_NONE = int(SceneClass.NONE)
_DRIVABLE = int(SceneClass.DRIVABLE)
_GROUND = int(SceneClass.GROUND)
_NOISE = int(SceneClass.NOISE)
_BARRIER = int(SceneClass.BARRIER)
_PEDESTRIAN = int(SceneClass.PEDESTRIAN)
_CYCLIST = int(SceneClass.CYCLIST)

# hit kinds of a point (LidarScratch.kind)
H_NONE = 0
H_GROUND = 1
H_WALL = 2
H_DISC = 3
H_BOX = 4


class RawLidarTables(NamedTuple):
    """Per-ring and per-column constants of the LiDAR."""

    az_c: np.ndarray
    """float64 [C] cos of the column azimuths (robot frame)"""
    az_s: np.ndarray
    tan_e: np.ndarray
    """float64 [R] tan of the ring elevations"""
    cos_e: np.ndarray
    sin_e: np.ndarray
    ground_d: np.ndarray
    """float64 [R] horizontal distance where the ring meets the ground (inf: never)"""
    d_max: np.ndarray
    """float64 [R] horizontal distance of the maximum range"""
    mount_x: float
    mount_h: float
    max_range: float
    min_range: float
    range_noise: float


class LidarScratch(NamedTuple):
    """Per-environment work arrays of :func:`lidar_env` (leading axis E; the kernels take
    one environment's rows, without it)."""

    wall_m: np.ndarray
    """float64 [E, C] horizontal distance to each column's wall within range [m], inf"""
    wall: np.ndarray
    """float64 [E, C, 3] class, height [m], reflectivity of each column's wall"""
    d: np.ndarray
    """float64 [E, R, C] horizontal distance of each beam's agent hit (where ``kind`` says)"""
    kind: np.ndarray
    """uint8 [E, R, C] ``H_DISC``, ``H_BOX`` or ``H_NONE`` (no agent: ground, wall or none)"""
    hid: np.ndarray
    """int16 [E, R, C] primitive slot of the agent"""


def raw_lidar_tables(cfg: RawLidarConfig) -> RawLidarTables:
    """The LiDAR's tables."""
    az = np.arange(cfg.columns, dtype=np.float64) * (_TWO_PI / cfg.columns)
    if cfg.rings > 1:
        el = np.radians(np.linspace(cfg.elevation_min_deg, cfg.elevation_max_deg, cfg.rings))
    else:
        el = np.radians(np.array([0.5 * (cfg.elevation_min_deg + cfg.elevation_max_deg)]))
    tan_e = np.tan(el)
    with np.errstate(divide="ignore"):
        ground = np.where(tan_e < 0.0, cfg.mount_height / np.where(tan_e < 0, -tan_e, 1.0), np.inf)
    return RawLidarTables(
        az_c=np.cos(az),
        az_s=np.sin(az),
        tan_e=tan_e,
        cos_e=np.cos(el),
        sin_e=np.sin(el),
        ground_d=ground,
        d_max=cfg.max_range * np.cos(el),
        mount_x=float(cfg.mount_x),
        mount_h=float(cfg.mount_height),
        max_range=float(cfg.max_range),
        min_range=float(cfg.min_range),
        range_noise=float(cfg.range_noise),
    )


def lidar_scratch(num_envs: int, tables: RawLidarTables) -> LidarScratch:
    """Work arrays for ``num_envs`` environments."""
    e, r, c = num_envs, tables.tan_e.shape[0], tables.az_c.shape[0]
    return LidarScratch(
        wall_m=np.zeros((e, c)),
        wall=np.zeros((e, c, 3)),
        d=np.zeros((e, r, c)),
        kind=np.zeros((e, r, c), np.uint8),
        hid=np.zeros((e, r, c), np.int16),
    )


@njit(cache=True)
def _trace_walls(pose, look, lt, sc, ls):
    """Each column's wall within range: horizontal distance, class, height, reflectivity."""
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    seed = look.seed
    wr = look.wr
    wall_m = ls.wall_m
    wall = ls.wall
    c = math.cos(yaw)
    s = math.sin(yaw)
    res = sc.res
    inv = 1.0 / res
    gx0 = (x + c * lt.mount_x - sc.ox) * inv
    gy0 = (y + s * lt.mount_x - sc.oy) * inv
    tmax = lt.max_range * inv
    ac = lt.az_c
    az = lt.az_s
    nc = ac.shape[0]
    for j in range(0, nc, 4):  # 4 rays in lockstep; a last group repeats the last column
        j1 = min(j + 1, nc - 1)
        j2 = min(j + 2, nc - 1)
        j3 = min(j + 3, nc - 1)
        t0, t1, t2, t3 = trace_occluders4(
            gx0, gy0,
            Ray(c * ac[j] - s * az[j], s * ac[j] + c * az[j], tmax),
            Ray(c * ac[j1] - s * az[j1], s * ac[j1] + c * az[j1], tmax),
            Ray(c * ac[j2] - s * az[j2], s * ac[j2] + c * az[j2], tmax),
            Ray(c * ac[j3] - s * az[j3], s * ac[j3] + c * az[j3], tmax),
            sc.clear,
        )  # fmt: skip
        wall_m[j] = t0
        wall_m[j1] = t1
        wall_m[j2] = t2
        wall_m[j3] = t3
    ny, nx = sc.clear.shape
    for j in range(nc):
        t = wall_m[j]
        if not (t < tmax):
            wall_m[j] = _INF
            continue
        wall_m[j] = t * res
        wdx = c * ac[j] - s * az[j]
        wdy = s * ac[j] + c * az[j]
        col = min(max(int(math.floor(gx0 + (t + 1e-7) * wdx)), 0), nx - 1)
        row = min(max(int(math.floor(gy0 + (t + 1e-7) * wdy)), 0), ny - 1)
        cls, height, _r, _g, _b, refl = block_info(seed, col, row, sc.block, wr)
        hx = gx0 + t * wdx
        hy = gy0 + t * wdy
        # cos(incidence) of a cell face, for the intensity
        if abs(hx - round(hx)) <= abs(hy - round(hy)):
            inc = abs(wdx)
        else:
            inc = abs(wdy)
        wall[j, 0] = cls
        wall[j, 1] = height
        wall[j, 2] = refl * (0.35 + 0.65 * inc)


@njit(cache=True, inline="always")
def _scene_hit(g, dm, te, mount_h, wm, wh):
    """The ground or wall a beam meets: (kind, horizontal distance), (H_NONE, inf) if none.

    :param g: where the ring meets the ground (inf: within no range); dm: the ring's
        horizontal reach; te: tan of its elevation; wm, wh: the column's wall distance and
        height (inf: no wall within range).
    """
    if wm < g and wm <= dm and mount_h + wm * te <= wh:
        return H_WALL, wm
    if g <= dm:
        return H_GROUND, g
    return H_NONE, _INF


@njit(cache=True, inline="always")
def _ring_span(lt, r, hgt):
    """Horizontal distances [lo, hi] where ring r's beam is between 0 and ``hgt`` high."""
    te = lt.tan_e[r]
    h = lt.mount_h
    if te > 0.0:
        return -_INF, (hgt - h) / te
    if te < 0.0:
        return (h - hgt) / (-te), h / (-te)
    return (-_INF, _INF) if hgt >= h else (_INF, -_INF)


@njit(cache=True)
def _agents(pose, agents, lt, ls):
    """Splat the cylinders and prisms over their columns; keep each beam's nearest hit.

    A beam's agent hit is kept where it is nearer than the ground or wall it meets (strictly:
    a tie stays with the scene, and among agents with the first, discs before boxes).
    """
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    discs = agents.discs
    boxes = agents.boxes
    wall_m = ls.wall_m
    wall = ls.wall
    d = ls.d
    kind = ls.kind
    hid = ls.hid
    c = math.cos(yaw)
    s = math.sin(yaw)
    nr, nc = d.shape
    lo_r = np.empty(nr)  # per ring: where the beam is between an agent's foot and top
    hi_r = np.empty(nr)
    az_c = lt.az_c  # locals: no reference count per read in the loops
    az_s = lt.az_s
    d_max = lt.d_max
    ground_d = lt.ground_d
    tan_e = lt.tan_e
    mount_h = lt.mount_h
    dth = _TWO_PI / nc
    reach = lt.max_range
    for i in range(discs.shape[0]):
        r = float(discs[i, 2])
        if r <= 0.0:
            continue
        wx = float(discs[i, 0]) - x
        wy = float(discs[i, 1]) - y
        rx = c * wx + s * wy - lt.mount_x
        ry = -s * wx + c * wy
        d2 = rx * rx + ry * ry
        if d2 <= r * r:  # the sensor inside: nothing to see of it
            continue
        dist = math.sqrt(d2)
        if dist - r >= reach:
            continue
        hgt = float(discs[i, 3])
        for ring in range(nr):
            lo, hi = _ring_span(lt, ring, hgt)
            lo_r[ring] = lo
            hi_r[ring] = min(hi, d_max[ring])
        phi = math.atan2(ry, rx)
        half = math.asin(min(r / dist, 1.0))
        j0 = int(math.floor((phi - half) / dth)) - 1
        j1 = int(math.ceil((phi + half) / dth)) + 1
        cc = d2 - r * r
        for jj in range(j0, j1 + 1):
            j = jj % nc
            b = az_c[j] * rx + az_s[j] * ry
            if b <= 0.0:
                continue
            q = b * b - cc
            if q < 0.0:
                continue
            sq = math.sqrt(q)
            t0 = b - sq
            t1 = b + sq
            for ring in range(nr):
                ent = max(t0, lo_r[ring])
                if ent <= min(t1, hi_r[ring]):
                    if kind[ring, j] != H_NONE:
                        cur = d[ring, j]
                    else:
                        _, cur = _scene_hit(ground_d[ring], d_max[ring], tan_e[ring], mount_h,
                                            wall_m[j], wall[j, 1])  # fmt: skip
                    if ent < cur:
                        d[ring, j] = ent
                        kind[ring, j] = H_DISC
                        hid[ring, j] = i
    for i in range(boxes.shape[0]):
        hl = float(boxes[i, 3])
        if hl <= 0.0:
            continue
        hw = float(boxes[i, 4])
        wx = float(boxes[i, 0]) - x
        wy = float(boxes[i, 1]) - y
        rx = c * wx + s * wy - lt.mount_x
        ry = -s * wx + c * wy
        dist = math.sqrt(rx * rx + ry * ry)
        if dist - math.sqrt(hl * hl + hw * hw) >= reach:
            continue
        psi = float(boxes[i, 2]) - yaw
        cp = math.cos(psi)
        sp = math.sin(psi)
        lx = -(cp * rx + sp * ry)  # the sensor in the box frame
        ly = -(-sp * rx + cp * ry)
        if abs(lx) <= hl and abs(ly) <= hw:
            continue
        hgt = float(boxes[i, 5])
        for ring in range(nr):
            lo, hi = _ring_span(lt, ring, hgt)
            lo_r[ring] = max(lo, 0.0)
            hi_r[ring] = min(hi, d_max[ring])
        phi = math.atan2(ry, rx)
        lo_a = 1e9
        hi_a = -1e9
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                qx = rx + sx * hl * cp - sy * hw * sp
                qy = ry + sx * hl * sp + sy * hw * cp
                a = (math.atan2(qy, qx) - phi + math.pi) % _TWO_PI - math.pi
                lo_a = min(lo_a, a)
                hi_a = max(hi_a, a)
        j0 = int(math.floor((phi + lo_a) / dth)) - 1
        j1 = int(math.ceil((phi + hi_a) / dth)) + 1
        for jj in range(j0, j1 + 1):
            j = jj % nc
            ldx = cp * az_c[j] + sp * az_s[j]
            ldy = -sp * az_c[j] + cp * az_s[j]
            t0, t1 = slab_2d(lx, ly, ldx, ldy, hl, hw)
            if t0 > t1 or t1 < 0.0:
                continue
            for ring in range(nr):
                ent = max(t0, lo_r[ring])
                if ent <= min(t1, hi_r[ring]):
                    if kind[ring, j] != H_NONE:
                        cur = d[ring, j]
                    else:
                        _, cur = _scene_hit(ground_d[ring], d_max[ring], tan_e[ring], mount_h,
                                            wall_m[j], wall[j, 1])  # fmt: skip
                    if ent < cur:
                        d[ring, j] = ent
                        kind[ring, j] = H_BOX
                        hid[ring, j] = i


@njit(cache=True)
def lidar_env(pose, agents, look, lt, sc, ls, out):
    """One environment's point cloud.

    :param pose: float64 [3] robot x, y [m], yaw [rad], world frame.
    :param agents: :class:`~.scene.RawAgents`; look: :class:`~.appearance.RawLook` (its
        seed, step, look, weather ranges and rain model).
    :param lt: :class:`RawLidarTables`; sc: :class:`~.scene.SceneArrays`.
    :param ls: this env's :class:`LidarScratch` rows.
    :param out: this env's :class:`~.rig.RawFrames` rows; its ``points`` (float32
        [R, C, 4] x, y, z [m], robot frame, intensity) and ``point_labels`` (uint8 [R, C]
        :class:`SceneClass` codes) are written.
    """
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    dcls = agents.dcls
    bcls = agents.bcls
    seed = look.seed
    step = look.step
    app = look.app
    rain = look.rain
    wall_m = ls.wall_m
    wall = ls.wall
    d = ls.d
    kind = ls.kind
    hid = ls.hid
    points = out.points
    labels = out.point_labels
    nr, nc = labels.shape
    # the tables' arrays as locals: no reference count per read in the loops
    ground_d = lt.ground_d
    d_max = lt.d_max
    tan_e = lt.tan_e
    cos_e = lt.cos_e
    sin_e = lt.sin_e
    az_c = lt.az_c
    az_s = lt.az_s
    mount_x = lt.mount_x
    mount_h = lt.mount_h
    noise = lt.range_noise
    cell = sc.cell
    ox = sc.ox
    oy = sc.oy
    _trace_walls(pose, look, lt, sc, ls)
    kind[:] = H_NONE
    _agents(pose, agents, lt, ls)
    c = math.cos(yaw)
    s = math.sin(yaw)
    inv = 1.0 / sc.res
    ny, nx = cell.shape
    weather = int(app[A_WEATHER])
    fog_range = app[A_LIDAR_RANGE]
    keys = lidar_weather_keys(seed, step)
    knoise = stream_key(seed, step, STREAM_LIDAR_NOISE)
    wet = 1.0 - 0.4 * app[A_WET]
    fog = weather == 2
    for r in range(nr):
        ce = cos_e[r]
        te = tan_e[r]
        ground_cos = max(-sin_e[r], 0.0)  # cos(incidence) on flat ground
        dmin = lt.min_range * ce
        g = ground_d[r]
        dm = d_max[r]
        for j in range(nc):
            kd = kind[r, j]
            if kd != H_NONE:
                dh = d[r, j]
            else:
                kd, dh = _scene_hit(g, dm, te, mount_h, wall_m[j], wall[j, 1])
            idx = r * nc + j
            slant = dh / ce if kd != H_NONE else _INF
            wk, slant_w = lidar_point_weather(weather, fog_range, slant, idx, keys, rain)
            if wk == 1 or (wk == 0 and (kd == H_NONE or dh < dmin)):
                points[r, j, 0] = 0.0
                points[r, j, 1] = 0.0
                points[r, j, 2] = 0.0
                points[r, j, 3] = 0.0
                labels[r, j] = _NONE
                continue
            if wk == 2:  # a rain drop near the sensor
                lab = _NOISE
                refl = 0.02 + 0.08 * draw(keys[3], idx + nr * nc)
                slant = slant_w
            else:
                px = mount_x + dh * az_c[j]
                py = dh * az_s[j]
                if kd == H_GROUND:
                    wx = x + c * px - s * py
                    wy = y + s * px + c * py
                    col = cell_index(math.floor((wx - ox) * inv))
                    row = cell_index(math.floor((wy - oy) * inv))
                    cv = cell[row, col] if (0 <= col < nx and 0 <= row < ny) else 0
                    if (cv & 3) == 1:
                        lab = _DRIVABLE
                        refl = 0.55 if cv >> 5 else 0.12  # paint in the cell, or asphalt
                    else:
                        lab = _GROUND
                        mat = (cv >> 2) & 7
                        refl = 0.3 if (mat == M_SIDEWALK or mat == M_KERB) else 0.25
                    refl *= wet * (0.35 + 0.65 * ground_cos)
                elif kd == H_WALL:
                    lab = int(wall[j, 0])
                    refl = wall[j, 2]
                elif kd == H_DISC:
                    lab = int(dcls[hid[r, j]])
                    cr, cg, cb = instance_colour(seed, lab, hid[r, j], 1)
                    refl = 0.15 + 0.5 * (cr + cg + cb) / 3.0
                else:
                    lab = int(bcls[hid[r, j]])
                    if lab == _BARRIER:
                        refl = 0.8  # retro-reflective stripes
                    else:
                        cr, cg, cb = instance_colour(seed, lab, hid[r, j], 0)
                        refl = 0.25 + 0.5 * (cr + cg + cb) / 3.0
            if noise > 0.0:
                slant += noise * (2.0 * draw(knoise, idx) - 1.0)
            if fog:
                refl *= math.exp(-slant / fog_range)
            dd = slant * ce
            points[r, j, 0] = mount_x + dd * az_c[j]
            points[r, j, 1] = dd * az_s[j]
            points[r, j, 2] = (
                0.0 if (kd == H_GROUND and wk == 0 and noise == 0.0) else (mount_h + dd * te)
            )
            points[r, j, 3] = min(max(refl, 0.0), 1.0)
            labels[r, j] = lab
