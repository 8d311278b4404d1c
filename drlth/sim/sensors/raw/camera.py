"""The RGB camera: image, traversability label and semantic image of one environment.

**Camera model.** The FPV mask's, reused exactly (:func:`drlth.sim.sensors.camera.
camera_tables`): pinhole at ``(camera_x, camera_y, camera_height)`` in the robot frame,
pitched down by ``p``; pixel (v, u) looks along ``D = a right + b down + forward`` with
``a = (u + 0.5 - W/2) / f``, ``b = (v + 0.5 - H/2) / f``, ``f = (W/2) / tan(hfov/2)``.

**Scene.** 2.5-D: flat ground ``z = 0``, and vertical extrusions on it. One sample per
pixel, at its centre (no anti-aliasing: the label must be the FPV's centre sample). A
pixel's ray meets, first:

* a **wall**: the void cells are extruded to the height of their block (buildings
  5-22 m, hedges 2-4.5 m; all taller than the camera, so that, as for the FPV's infinitely
  tall occluders, a wall hides all ground behind it). The wall is found as the FPV finds
  its occluders: ``K`` horizontal rays from the camera (the FPV's 256 at 84 columns),
  traced cell by cell (:func:`~drlth.sim.sensors.raster.trace_occluders4`), and each pixel
  takes the wall of the ray nearest its azimuth. A rising ray that passes above the first
  wall sees the sky (walls behind it are not looked for);
* an **agent**: a pedestrian or cyclist is a vertical cylinder, a vehicle, parked car or
  barrier a vertical prism, hit exactly (ray against the footprint, then against the top),
  the FPV's arithmetic;
* the **ground** (``t_g = h / (-D_z)``), coloured by its map cell's material, paint and
  texture (:mod:`.scene`, :mod:`.appearance`), or
* the **sky**.

**Label.** 1 where the FPV mask is 1: the pixel's ground point lies within
``camera_range`` (the FPV's ``valid``), nearer than the wall of its ray as the FPV measures
it (traced up to ``camera_range``), on a drivable non-void cell, and no agent is hit first.
It is computed from the same hits as the image, with the FPV's expressions in the FPV's
order, so it equals :class:`~drlth.sim.sensors.SensorRig`'s clean FPV mask bit for bit at
the FPV's size (tests/sim/sensors/raw/test_raw_camera.py).

**Semantic image.** The :class:`~drlth.sim.sensors.raw.config.SceneClass` of what each
pixel sees (sky: ``NONE``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.errors import ConfigError
from drlth.sim.rng import mix64
from drlth.sim.sensors.camera import CameraView, Prism, camera_tables
from drlth.sim.sensors.camera import _bbox as prism_bbox
from drlth.sim.sensors.config import SensorConfig
from drlth.sim.sensors.lidar import slab_2d
from drlth.sim.sensors.noise import stream_key
from drlth.sim.sensors.raster import Ray, cell_index, trace_occluders4
from drlth.sim.sensors.raw.appearance import (
    A_AMBIENT,
    A_CONTRAST,
    A_FOG,
    A_GAIN,
    A_GROUND,
    A_NOISE,
    A_PAINT_WEAR,
    A_SKY_HORIZON,
    A_SKY_TOP,
    A_STREET,
    A_STREET_COLOUR,
    A_SUN,
    A_SUN_LIGHT,
    A_TEXTURE,
    A_TEXTURE_COARSE,
    A_VISIBILITY,
    A_WEATHER,
    A_WET,
    A_WHITE,
    A_WINDOWS_LIT,
    A_YELLOW,
    STREAM_PIXEL_NOISE,
    STREAM_TEXTURE,
    STREAM_WINDOWS,
    block_info,
    cell_noise,
    instance_colour,
)
from drlth.sim.sensors.raw.config import RawCameraConfig, SceneClass
from drlth.sim.sensors.raw.scene import M_VOID, P_NONE, P_YELLOW
from drlth.sim.sensors.raw.weather import (
    CONTRAST_MID,
    Headlights,
    LitPoint,
    fog_keep,
    headlight,
    rain_streaks,
)

# what a pixel's ray meets first (CameraScratch.kind)
K_SKY = 0
K_GROUND = 1
K_WALL = 2
K_DISC = 3
K_DISC_TOP = 4
K_BOX = 5
K_BOX_TOP = 6

# wall of an occluder ray (CameraScratch.wall): class, height, colour, face, reflectivity
W_CLASS = 0
W_HEIGHT = 1
W_RGB = 2
W_FACE = 5  # 0: the ray entered through an x boundary of the cell, 1: a y boundary
W_REFL = 6
N_WALL = 7

_INF = 1e300
_NONE = int(SceneClass.NONE)
_DRIVABLE = int(SceneClass.DRIVABLE)
_GROUND = int(SceneClass.GROUND)
_BUILDING = int(SceneClass.BUILDING)
_PEDESTRIAN = int(SceneClass.PEDESTRIAN)
_CYCLIST = int(SceneClass.CYCLIST)
_VEHICLE = int(SceneClass.VEHICLE)
_PARKED = int(SceneClass.PARKED_CAR)
_BARRIER = int(SceneClass.BARRIER)


class RawCameraTables(NamedTuple):
    """Per-pixel constants of the camera, flattened row-major over [H, W] (P = H W).

    Only what the label needs bit for bit (the FPV's float64 values) and the pixel's ray are
    stored; the rest is recomputed per pixel: the kernels stream these tables once per
    pass, and an env's tables, scratch and images fit a 512 KB L2 cache at 84x84.
    """

    dx: np.ndarray
    """float64 [P] ray direction, robot frame (the FPV's ``camera_tables``)"""
    dy: np.ndarray
    dz: np.ndarray
    tg: np.ndarray
    """float64 [P] ray parameter of the ground point (0 where the ray does not descend)"""
    s: np.ndarray
    """float64 [P] horizontal distance camera -> ground point [m] (0 where none)"""
    flags: np.ndarray
    """uint8 [P] bit 0: the ray descends; bit 1: the FPV's ``valid`` (ground within
    ``camera_range``)"""
    ray: np.ndarray
    """int16 [P] the pixel's occluder ray"""
    ray_c: np.ndarray
    """float64 [K] robot-frame directions of the occluder rays"""
    ray_s: np.ndarray
    cam_x: float
    cam_y: float
    cam_h: float
    max_range: float
    """[m] the FPV's ``camera_range``"""
    far: float
    """[m] how far the image sees walls and agents"""
    focal: float
    pitch: float
    tan_outer: float
    """tan of the headlight beam's horizontal half-angle"""
    tan_inner: float
    """tan of where the beam's soft horizontal edge starts"""


class CameraScratch(NamedTuple):
    """Per-environment work arrays of :func:`camera_env` (leading axis E; the kernels take
    one environment's rows, without it)."""

    wall_m: np.ndarray
    """float64 [E, K] distance to the wall of each occluder ray within ``far`` [m], inf"""
    reach_m: np.ndarray
    """float64 [E, K] the FPV's occluder distance of each ray [m]"""
    wall: np.ndarray
    """float64 [E, K, N_WALL] the wall of each ray (``W_*``)"""
    t: np.ndarray
    """float64 [E, P] ray parameter of the first hit"""
    kind: np.ndarray
    """uint8 [E, P] ``K_*``"""
    hid: np.ndarray
    """int16 [E, P] occluder ray (walls) or primitive slot (agents)"""


def occluder_rays(sensor: SensorConfig, cfg: RawCameraConfig) -> int:
    """The camera's occluder rays: the FPV's count scaled to the image width."""
    if cfg.occluder_rays:
        return cfg.occluder_rays
    return max(4, int(round(sensor.camera_occluder_rays * cfg.width / sensor.fpv_width)))


def raw_camera_tables(
    sensor: SensorConfig, cfg: RawCameraConfig, headlight_half_angle_deg: float
) -> RawCameraTables:
    """The camera's tables: the FPV's camera model at ``cfg``'s image size.

    :raises ConfigError: with more than 32767 occluder rays (int16 indices).
    """
    rays = occluder_rays(sensor, cfg)
    if rays > 32767:
        raise ConfigError(f"raw.camera.occluder_rays must be <= 32767, got {rays}")
    t = camera_tables(
        cfg.width,
        cfg.height,
        sensor.camera_hfov_deg,
        sensor.camera_pitch_deg,
        sensor.camera_x,
        sensor.camera_y,
        sensor.camera_height,
        sensor.camera_range,
        rays,
    )
    down = t.dz < -1e-12  # as camera_tables decides
    tg = np.where(down, sensor.camera_height / np.where(down, -t.dz, 1.0), 0.0)
    s = np.where(down, tg * np.hypot(t.dx, t.dy), 0.0)
    half = math.radians(headlight_half_angle_deg)
    tables = RawCameraTables(
        dx=t.dx,
        dy=t.dy,
        dz=t.dz,
        tg=tg,
        s=s,
        flags=(down.astype(np.uint8) | (t.valid << 1)).astype(np.uint8),
        ray=t.ray.astype(np.int16),
        ray_c=t.ray_c,
        ray_s=t.ray_s,
        cam_x=float(sensor.camera_x),
        cam_y=float(sensor.camera_y),
        cam_h=float(sensor.camera_height),
        max_range=float(sensor.camera_range),
        far=float(cfg.far),
        focal=float(t.focal),
        pitch=float(t.pitch),
        tan_outer=math.tan(half),
        tan_inner=math.tan(0.7 * half),
    )
    # the label's equality with the FPV rests on these being the FPV's own values (the
    # kernel recomputes the ground point as camera_x + tg dx, the FPV's expression)
    v = t.valid.astype(bool)
    assert np.array_equal(tables.tg[v], t.tg[v]) and np.array_equal(tables.s[v], t.s[v])
    assert np.array_equal((sensor.camera_x + tg * t.dx)[v], t.gx[v])
    return tables


def camera_scratch(num_envs: int, tables: RawCameraTables) -> CameraScratch:
    """Work arrays for ``num_envs`` environments."""
    e, k, p = num_envs, tables.ray_c.shape[0], tables.dx.shape[0]
    return CameraScratch(
        wall_m=np.zeros((e, k)),
        reach_m=np.zeros((e, k)),
        wall=np.zeros((e, k, N_WALL)),
        t=np.zeros((e, p)),
        kind=np.zeros((e, p), np.uint8),
        hid=np.zeros((e, p), np.int16),
    )


@njit(cache=True)
def _trace_walls(pose, look, ct, sc, scratch):
    """Walls of the occluder rays from the camera: distance (image and FPV) and look."""
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    seed = look.seed
    wr = look.wr
    wall_m = scratch.wall_m
    reach_m = scratch.reach_m
    wall = scratch.wall
    c = math.cos(yaw)
    s = math.sin(yaw)
    res = sc.res
    inv = 1.0 / res
    cwx = x + c * ct.cam_x - s * ct.cam_y
    cwy = y + s * ct.cam_x + c * ct.cam_y
    gx0 = (cwx - sc.ox) * inv
    gy0 = (cwy - sc.oy) * inv
    tfar = ct.far * inv
    t40 = ct.max_range * inv
    rc = ct.ray_c
    rs = ct.ray_s
    nk = rc.shape[0]
    for k in range(0, nk, 4):  # 4 rays in lockstep; a last group repeats the last ray
        k1 = min(k + 1, nk - 1)
        k2 = min(k + 2, nk - 1)
        k3 = min(k + 3, nk - 1)
        t0, t1, t2, t3 = trace_occluders4(
            gx0, gy0,
            Ray(c * rc[k] - s * rs[k], s * rc[k] + c * rs[k], tfar),
            Ray(c * rc[k1] - s * rs[k1], s * rc[k1] + c * rs[k1], tfar),
            Ray(c * rc[k2] - s * rs[k2], s * rc[k2] + c * rs[k2], tfar),
            Ray(c * rc[k3] - s * rs[k3], s * rc[k3] + c * rs[k3], tfar),
            sc.clear,
        )  # fmt: skip
        wall_m[k] = t0
        wall_m[k1] = t1
        wall_m[k2] = t2
        wall_m[k3] = t3
    ny, nx = sc.clear.shape
    for k in range(nk):
        t = wall_m[k]
        # the FPV traces to camera_range: it finds the same wall when it lies nearer
        # (the same steps up to there, raster.trace_occluders), else it reports that range
        reach_m[k] = (t if t < t40 else t40) * res
        if not (t < tfar):
            wall_m[k] = _INF
            continue
        wall_m[k] = t * res
        wdx = c * rc[k] - s * rs[k]
        wdy = s * rc[k] + c * rs[k]
        hx = gx0 + t * wdx
        hy = gy0 + t * wdy
        col = min(max(int(math.floor(hx + 1e-7 * wdx)), 0), nx - 1)
        row = min(max(int(math.floor(hy + 1e-7 * wdy)), 0), ny - 1)
        cls, height, r, g, b, refl = block_info(seed, col, row, sc.block, wr)
        wall[k, W_CLASS] = cls
        wall[k, W_HEIGHT] = height
        wall[k, W_RGB] = r
        wall[k, W_RGB + 1] = g
        wall[k, W_RGB + 2] = b
        fx = abs(hx - round(hx))
        fy = abs(hy - round(hy))
        wall[k, W_FACE] = 0.0 if fx <= fy else 1.0
        wall[k, W_REFL] = refl


@njit(cache=True)
def _first_hits(pose, ct, sc, scratch, label):
    """Ground, wall or sky of every pixel, and the label (uint8 [P]) of the ground pixels."""
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    wall_m = scratch.wall_m
    reach_m = scratch.reach_m
    wall = scratch.wall
    t = scratch.t
    kind = scratch.kind
    hid = scratch.hid
    c = math.cos(yaw)
    s = math.sin(yaw)
    inv = 1.0 / sc.res
    ox = sc.ox
    oy = sc.oy
    cell = sc.cell
    ny, nx = cell.shape
    # the tables as locals: a named tuple's field read in a loop costs a reference count
    ray = ct.ray
    flags = ct.flags
    ts = ct.s
    ttg = ct.tg
    tdx = ct.dx
    tdy = ct.dy
    tdz = ct.dz
    cam_x = ct.cam_x
    cam_y = ct.cam_y
    cam_h = ct.cam_h
    for p in range(ray.shape[0]):
        k = ray[p]
        wm = wall_m[k]
        label[p] = 0
        hid[p] = k
        f = flags[p]
        if f & 1:
            if ts[p] < wm:
                kind[p] = K_GROUND
                t[p] = ttg[p]
                if (f & 2) and ts[p] < reach_m[k]:
                    # the FPV's mark_free_ground, expression for expression (its ground
                    # point is camera_tables' gx = camera_x + tg dx)
                    gx = cam_x + ttg[p] * tdx[p]
                    gy = cam_y + ttg[p] * tdy[p]
                    wx = x + c * gx - s * gy
                    wy = y + s * gx + c * gy
                    col = cell_index(math.floor((wx - ox) * inv))
                    row = cell_index(math.floor((wy - oy) * inv))
                    if 0 <= col < nx and 0 <= row < ny and (cell[row, col] & 3) == 1:
                        label[p] = 1
            else:
                kind[p] = K_WALL
                t[p] = wm / math.hypot(tdx[p], tdy[p])
        else:
            kind[p] = K_SKY
            t[p] = _INF
            if wm < _INF:
                tw = wm / math.hypot(tdx[p], tdy[p])
                if cam_h + tw * tdz[p] <= wall[k, W_HEIGHT]:
                    kind[p] = K_WALL
                    t[p] = tw


@njit(cache=True)
def _agents(pose, agents, ct, ww, hh, scratch, label):
    """Cylinders and prisms: the first hit of every pixel they cover, and the label
    (uint8 [P]; ``ww``, ``hh``: the image's width and height).

    The label part is the FPV's ``fpv_render`` agent loop, expression for expression.
    """
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    discs = agents.discs
    boxes = agents.boxes
    t = scratch.t
    kind = scratch.kind
    hid = scratch.hid
    c = math.cos(yaw)
    s = math.sin(yaw)
    cam_h = ct.cam_h
    cp = math.cos(ct.pitch)
    sp = math.sin(ct.pitch)
    view = CameraView(cam_h, cp, sp, ct.focal, ww, hh)
    tdx = ct.dx
    tdy = ct.dy
    tdz = ct.dz
    ttg = ct.tg
    for i in range(discs.shape[0]):
        r = float(discs[i, 2])
        if r <= 0.0:
            continue
        wx = float(discs[i, 0]) - x
        wy = float(discs[i, 1]) - y
        qx = c * wx + s * wy - ct.cam_x
        qy = -s * wx + c * wy - ct.cam_y
        gap = math.sqrt(qx * qx + qy * qy) - r
        if gap > ct.far:
            continue
        in_fpv = not (gap > ct.max_range)
        hgt = float(discs[i, 3])
        u0, u1, v0, v1 = prism_bbox(Prism(qx, qy, r, r, hgt), view)
        for vv in range(v0, v1 + 1):
            for uu in range(u0, u1 + 1):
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
                dzp = tdz[p]
                if dzp < 0.0:
                    th = (cam_h - hgt) / (-tdz[p])
                    if in_fpv and label[p] == 1 and max(t0, 0.0, th) <= min(t1, ttg[p]):
                        label[p] = 0
                    lo = th
                    hi = ttg[p]
                elif hgt > cam_h:
                    lo = -_INF
                    hi = (hgt - cam_h) / dzp if dzp > 0.0 else _INF
                else:
                    continue
                ent = max(t0, 0.0, lo)
                if ent <= min(t1, hi) and (ent < t[p] or (kind[p] == K_GROUND and ent <= t[p])):
                    t[p] = ent
                    kind[p] = K_DISC_TOP if (lo > t0 and lo >= 0.0 and ent == lo) else K_DISC
                    hid[p] = i
    for i in range(boxes.shape[0]):
        hl = float(boxes[i, 3])
        if hl <= 0.0:
            continue
        hw = float(boxes[i, 4])
        wx = float(boxes[i, 0]) - x
        wy = float(boxes[i, 1]) - y
        qx = c * wx + s * wy - ct.cam_x
        qy = -s * wx + c * wy - ct.cam_y
        gap = math.sqrt(qx * qx + qy * qy) - math.sqrt(hl * hl + hw * hw)
        if gap > ct.far:
            continue
        in_fpv = not (gap > ct.max_range)
        psi = float(boxes[i, 2]) - yaw
        cb = math.cos(psi)
        sb = math.sin(psi)
        ex = abs(hl * cb) + abs(hw * sb)
        ey = abs(hl * sb) + abs(hw * cb)
        hgt = float(boxes[i, 5])
        u0, u1, v0, v1 = prism_bbox(Prism(qx, qy, ex, ey, hgt), view)
        lx = -(cb * qx + sb * qy)
        ly = -(-sb * qx + cb * qy)
        for vv in range(v0, v1 + 1):
            for uu in range(u0, u1 + 1):
                p = vv * ww + uu
                ldx = cb * tdx[p] + sb * tdy[p]
                ldy = -sb * tdx[p] + cb * tdy[p]
                t0, t1 = slab_2d(lx, ly, ldx, ldy, hl, hw)
                if t0 > t1:
                    continue
                dzp = tdz[p]
                if dzp < 0.0:
                    th = (cam_h - hgt) / (-tdz[p])
                    if in_fpv and label[p] == 1 and max(t0, 0.0, th) <= min(t1, ttg[p]):
                        label[p] = 0
                    lo = th
                    hi = ttg[p]
                elif hgt > cam_h:
                    lo = -_INF
                    hi = (hgt - cam_h) / dzp if dzp > 0.0 else _INF
                else:
                    continue
                ent = max(t0, 0.0, lo)
                if ent <= min(t1, hi) and (ent < t[p] or (kind[p] == K_GROUND and ent <= t[p])):
                    t[p] = ent
                    kind[p] = K_BOX_TOP if (lo > t0 and lo >= 0.0 and ent == lo) else K_BOX
                    hid[p] = i


@njit(cache=True, inline="always")
def _light(app, night, lamp, pt, beams):
    """Illuminance (r, g, b) of a surface point (:class:`~.weather.LitPoint`: world normal nw,
    robot-frame point q and normal nr).

    :param app: the episode's look; night: whether it is night.
    :param lamp: the street lights' illuminance at the point (0..1).
    :param beams: the :class:`~.weather.Headlights`.
    """
    nwx = pt.nwx
    nwy = pt.nwy
    nwz = pt.nwz
    e = app[A_AMBIENT] + app[A_SUN_LIGHT] * max(
        0.0, nwx * app[A_SUN] + nwy * app[A_SUN + 1] + nwz * app[A_SUN + 2]
    )
    er = e
    eg = e
    eb = e
    if night:
        hl = headlight(app, pt, beams)
        st = app[A_STREET] * lamp
        er += hl + st * app[A_STREET_COLOUR]
        eg += hl + st * app[A_STREET_COLOUR + 1]
        eb += 0.95 * hl + st * app[A_STREET_COLOUR + 2]
    return er, eg, eb


@njit(cache=True, inline="always")
def _lamp(light, ox, oy, inv, wx, wy):
    """Street-light illuminance (0..1) at a world point (0 outside the map)."""
    col = int(math.floor((wx - ox) * inv))
    row = int(math.floor((wy - oy) * inv))
    ny, nx = light.shape
    if 0 <= col < nx and 0 <= row < ny:
        return light[row, col] * (1.0 / 255.0)
    return 0.0


@njit(cache=True)
def _shade(pose, agents, look, ct, sc, scratch, rgb, sem):
    """Colour and class of every pixel: shading, fog, then the lens (contrast, exposure,
    white balance, noise, gamma) into ``rgb`` (uint8 [P, 3]) and ``sem`` (uint8 [P])."""
    x = pose[0]
    y = pose[1]
    yaw = pose[2]
    discs = agents.discs
    boxes = agents.boxes
    dcls = agents.dcls
    bcls = agents.bcls
    seed = look.seed
    step = look.step
    app = look.app
    lut = look.lut
    wall = scratch.wall
    t = scratch.t
    kind = scratch.kind
    hid = scratch.hid
    # the tables' arrays as locals: a named tuple's field read inside this branchy loop
    # costs a reference count each time (it tripled the time of the whole shading)
    tdx = ct.dx
    tdy = ct.dy
    tdz = ct.dz
    ttg = ct.tg
    cam_x = ct.cam_x
    cam_y = ct.cam_y
    cam_h = ct.cam_h
    far = ct.far
    beams = Headlights(cam_x, ct.tan_outer, ct.tan_inner)
    cell = sc.cell
    paint = sc.paint
    light = sc.light
    ox = sc.ox
    oy = sc.oy
    c = math.cos(yaw)
    s = math.sin(yaw)
    res = sc.res
    inv = 1.0 / res
    ny, nx = cell.shape
    cwx = x + c * cam_x - s * cam_y
    cwy = y + s * cam_x + c * cam_y
    night = int(app[A_WEATHER]) == 1
    ktex = stream_key(seed, 0, STREAM_TEXTURE)
    kwin = stream_key(seed, 0, STREAM_WINDOWS)
    vis = app[A_VISIBILITY]
    wet = app[A_WET]
    tex = app[A_TEXTURE]
    tex2 = app[A_TEXTURE_COARSE]
    wear = app[A_PAINT_WEAR]
    skh0 = app[A_SKY_HORIZON]
    skh1 = app[A_SKY_HORIZON + 1]
    skh2 = app[A_SKY_HORIZON + 2]
    # the lens
    knoise = stream_key(seed, step, STREAM_PIXEL_NOISE)
    contrast = app[A_CONTRAST]
    amp = app[A_NOISE]
    g0 = app[A_GAIN]
    g1 = app[A_GAIN + 1]
    g2 = app[A_GAIN + 2]
    top = float(lut.shape[0] - 1)
    inv21 = 2.0 / 2097152.0
    for p in range(tdx.shape[0]):
        kd = kind[p]
        ddx = tdx[p]
        ddy = tdy[p]
        ddz = tdz[p]
        dwx = c * ddx - s * ddy
        dwy = s * ddx + c * ddy
        tp = t[p]
        norm = math.sqrt(ddx * ddx + ddy * ddy + ddz * ddz)
        dist = tp * norm
        er = 0.0  # emitted light (lamps, lit windows)
        eg = 0.0
        eb = 0.0
        if kd == K_SKY:
            el = ddz / norm
            a = min(max(2.2 * el + 0.05, 0.0), 1.0)
            r = skh0 + (app[A_SKY_TOP] - skh0) * a
            g = skh1 + (app[A_SKY_TOP + 1] - skh1) * a
            b = skh2 + (app[A_SKY_TOP + 2] - skh2) * a
            if int(app[A_WEATHER]) == 0:  # the sun's glow
                cs = (dwx * app[A_SUN] + dwy * app[A_SUN + 1] + ddz * app[A_SUN + 2]) / norm
                if cs > 0.97:
                    gl = ((cs - 0.97) / 0.03) ** 4 * 1.5
                    r += gl
                    g += gl
                    b += 0.9 * gl
            sem[p] = _NONE
            dist = far
        elif kd == K_GROUND:
            gx = cam_x + ttg[p] * ddx
            gy = cam_y + ttg[p] * ddy
            wx = x + c * gx - s * gy
            wy = y + s * gx + c * gy
            col = cell_index(math.floor((wx - ox) * inv))
            row = cell_index(math.floor((wy - oy) * inv))
            cv = cell[row, col] if (0 <= col < nx and 0 <= row < ny) else 0
            mat = (cv >> 2) & 7
            sem[p] = _DRIVABLE if (cv & 3) == 1 else _GROUND
            a = A_GROUND + 3 * mat
            r = app[a]
            g = app[a + 1]
            b = app[a + 2]
            if cv >> 5:  # paint in this cell: where, at half the cell side
                pc = int(math.floor((wx - ox) * 2.0 * inv))
                pr = int(math.floor((wy - oy) * 2.0 * inv))
                pv = paint[pr, pc]
                if pv != P_NONE and 0.5 + 0.5 * cell_noise(ktex ^ 7, pc, pr) >= 0.8 * wear:
                    a = A_YELLOW if pv == P_YELLOW else A_WHITE
                    r = app[a]
                    g = app[a + 1]
                    b = app[a + 2]
            m = (
                1.0
                + tex * cell_noise(ktex, col, row)
                + tex2 * cell_noise(ktex ^ 1, col >> 3, row >> 3)
            )
            if wet > 0.0 and mat != M_VOID:
                m *= 1.0 - 0.45 * wet
            lamp = _lamp(light, ox, oy, inv, wx, wy) if night else 0.0
            lr, lg, lb = _light(app, night, lamp, LitPoint(0.0, 0.0, 1.0, gx, gy, 0.0, 0.0, 0.0),
                                beams)  # fmt: skip
            r *= m * lr
            g *= m * lg
            b *= m * lb
            if wet > 0.0 and mat != M_VOID:
                ci = -ddz / norm
                f = 0.04 + 0.96 * (1.0 - ci) ** 5
                puddle = 0.5 + 0.5 * max(0.0, cell_noise(ktex ^ 3, col >> 4, row >> 4))
                f *= wet * puddle
                r = r * (1.0 - f) + skh0 * f
                g = g * (1.0 - f) + skh1 * f
                b = b * (1.0 - f) + skh2 * f
        elif kd == K_WALL:
            k = hid[p]
            hx = cwx + tp * dwx
            hy = cwy + tp * dwy
            hz = cam_h + tp * ddz
            cls = int(wall[k, W_CLASS])
            sem[p] = cls
            if wall[k, W_FACE] == 0.0:
                nwx = -1.0 if dwx > 0.0 else 1.0
                nwy = 0.0
                along = hy
            else:
                nwx = 0.0
                nwy = -1.0 if dwy > 0.0 else 1.0
                along = hx
            r = wall[k, W_RGB]
            g = wall[k, W_RGB + 1]
            b = wall[k, W_RGB + 2]
            if cls == _BUILDING:
                fz = hz / 3.0 - math.floor(hz / 3.0)
                fa = along / 2.6 - math.floor(along / 2.6)
                if hz > 0.9 and 0.3 < fz < 0.78 and 0.22 < fa < 0.78:  # a window
                    r = 0.05 + 0.3 * skh0
                    g = 0.06 + 0.3 * skh1
                    b = 0.08 + 0.3 * skh2
                    if (
                        night
                        and 0.5
                        + 0.5
                        * cell_noise(kwin, int(math.floor(along / 2.6)), int(math.floor(hz / 3.0)))
                        < app[A_WINDOWS_LIT]
                    ):
                        er = 0.55
                        eg = 0.42
                        eb = 0.22
                elif hz < 0.3:  # plinth
                    r *= 0.6
                    g *= 0.6
                    b *= 0.6
                else:
                    m = 1.0 + 0.08 * cell_noise(
                        ktex ^ 5, int(math.floor(along * 2.0)), int(math.floor(hz * 2.0))
                    )
                    r *= m
                    g *= m
                    b *= m
            else:  # vegetation
                m = 1.0 + 0.45 * cell_noise(
                    ktex ^ 6, int(math.floor(along / 0.35)), int(math.floor(hz / 0.35))
                )
                r *= m
                g *= m
                b *= m
            qx = cam_x + tp * ddx
            qy = cam_y + tp * ddy
            lamp = 0.0
            if night:  # the pool in front of the wall, fading up the wall over 6 m
                lamp = _lamp(light, ox, oy, inv, hx + 0.3 * nwx, hy + 0.3 * nwy)
                lamp *= max(0.0, 1.0 - hz / 6.0)
            lr, lg, lb = _light(
                app, night, lamp,
                LitPoint(nwx, nwy, 0.0, qx, qy, hz, c * nwx + s * nwy, -s * nwx + c * nwy), beams,
            )  # fmt: skip
            r = r * lr + er
            g = g * lg + eg
            b = b * lb + eb
        elif kd == K_DISC or kd == K_DISC_TOP:
            i = hid[p]
            hx = cwx + tp * dwx
            hy = cwy + tp * dwy
            hz = cam_h + tp * ddz
            cls = int(dcls[i])
            sem[p] = cls
            rad = float(discs[i, 2])
            hgt = float(discs[i, 3])
            if kd == K_DISC_TOP:
                nwx = 0.0
                nwy = 0.0
                nwz = 1.0
            else:
                nwx = (hx - float(discs[i, 0])) / rad
                nwy = (hy - float(discs[i, 1])) / rad
                nwz = 0.0
            zr = hz / hgt if hgt > 0.0 else 0.0
            if cls == _CYCLIST:
                if hz < 0.3:
                    r, g, b = 0.03, 0.03, 0.03
                elif hz < 0.95:
                    r, g, b = instance_colour(seed, cls, i, 0)
                elif hz < 1.45:
                    r, g, b = instance_colour(seed, cls, i, 1)
                else:
                    r, g, b = instance_colour(seed, cls, i, 0)
            else:  # a pedestrian
                if zr < 0.04:
                    r, g, b = 0.03, 0.03, 0.03
                elif zr < 0.47:
                    r, g, b = instance_colour(seed, cls, i, 0)
                elif zr < 0.82:
                    r, g, b = instance_colour(seed, cls, i, 1)
                elif zr < 0.95 and kd == K_DISC:
                    r, g, b = instance_colour(seed, cls, i, 2)
                else:
                    r, g, b = 0.05, 0.035, 0.02  # hair
            qx = cam_x + tp * ddx
            qy = cam_y + tp * ddy
            lr, lg, lb = _light(
                app, night, _lamp(light, ox, oy, inv, hx, hy) if night else 0.0,
                LitPoint(nwx, nwy, nwz, qx, qy, hz, c * nwx + s * nwy, -s * nwx + c * nwy), beams,
            )  # fmt: skip
            r *= lr
            g *= lg
            b *= lb
        else:  # a box or its top
            i = hid[p]
            hx = cwx + tp * dwx
            hy = cwy + tp * dwy
            hz = cam_h + tp * ddz
            cls = int(bcls[i])
            sem[p] = cls
            byaw = float(boxes[i, 2])
            cb = math.cos(byaw)
            sb = math.sin(byaw)
            hl = float(boxes[i, 3])
            hw = float(boxes[i, 4])
            hgt = float(boxes[i, 5])
            ex = hx - float(boxes[i, 0])
            ey = hy - float(boxes[i, 1])
            lx = cb * ex + sb * ey
            ly = -sb * ex + cb * ey
            xface = abs(hl - abs(lx)) < abs(hw - abs(ly))
            if kd == K_BOX_TOP:
                nwx = 0.0
                nwy = 0.0
                nwz = 1.0
            elif xface:
                sg = 1.0 if lx > 0.0 else -1.0
                nwx = sg * cb
                nwy = sg * sb
                nwz = 0.0
            else:
                sg = 1.0 if ly > 0.0 else -1.0
                nwx = -sg * sb
                nwy = sg * cb
                nwz = 0.0
            if cls == _BARRIER:
                stripe = int(math.floor((lx + hl) / 0.5)) % 2
                r, g, b = instance_colour(seed, cls, i, stripe)
            else:  # vehicles and parked cars
                if hz < 0.32:
                    r, g, b = 0.02, 0.02, 0.02
                elif hz < 0.63 * hgt or kd == K_BOX_TOP:
                    r, g, b = instance_colour(seed, cls, i, 0)
                    if (
                        kd != K_BOX_TOP
                        and xface
                        and 0.42 * hgt < hz < 0.58 * hgt
                        and (abs(ly) > hw - 0.45)
                    ):
                        front = lx > 0.0
                        r, g, b = (0.85, 0.85, 0.8) if front else (0.45, 0.02, 0.02)
                        if night and cls == _VEHICLE:
                            er, eg, eb = (1.6, 1.5, 1.2) if front else (0.9, 0.04, 0.03)
                elif hz < 0.9 * hgt:
                    r = 0.04 + 0.3 * skh0
                    g = 0.05 + 0.3 * skh1
                    b = 0.06 + 0.3 * skh2
                else:
                    r, g, b = instance_colour(seed, cls, i, 0)
            qx = cam_x + tp * ddx
            qy = cam_y + tp * ddy
            lr, lg, lb = _light(
                app, night, _lamp(light, ox, oy, inv, hx, hy) if night else 0.0,
                LitPoint(nwx, nwy, nwz, qx, qy, hz, c * nwx + s * nwy, -s * nwx + c * nwy), beams,
            )  # fmt: skip
            r = r * lr + er
            g = g * lg + eg
            b = b * lb + eb
        keep = fog_keep(dist, vis)
        if keep < 1.0:
            r = r * keep + app[A_FOG] * (1.0 - keep)
            g = g * keep + app[A_FOG + 1] * (1.0 - keep)
            b = b * keep + app[A_FOG + 2] * (1.0 - keep)
        h = mix64(knoise + np.uint64(p) * np.uint64(0x9E3779B97F4A7C15))
        r = (CONTRAST_MID + (r - CONTRAST_MID) * contrast) * g0 + amp * (
            float(h & np.uint64(0x1FFFFF)) * inv21 - 1.0
        )
        g = (CONTRAST_MID + (g - CONTRAST_MID) * contrast) * g1 + amp * (
            float((h >> np.uint64(21)) & np.uint64(0x1FFFFF)) * inv21 - 1.0
        )
        b = (CONTRAST_MID + (b - CONTRAST_MID) * contrast) * g2 + amp * (
            float((h >> np.uint64(42)) & np.uint64(0x1FFFFF)) * inv21 - 1.0
        )
        rgb[p, 0] = lut[int(min(max(r, 0.0), 1.0) * top + 0.5)]
        rgb[p, 1] = lut[int(min(max(g, 0.0), 1.0) * top + 0.5)]
        rgb[p, 2] = lut[int(min(max(b, 0.0), 1.0) * top + 0.5)]


@njit(cache=True)
def camera_env(pose, agents, look, ct, sc, scratch, out):
    """Render one environment's camera: image, label and classes.

    :param pose: float64 [3] robot x, y [m], yaw [rad], world frame.
    :param agents: :class:`~.scene.RawAgents` (the simulator's primitives and their
        classes).
    :param look: :class:`~.appearance.RawLook` (seed and step: the frame's noise, streaks;
        the episode's look, its weather ranges and the gamma table).
    :param ct: :class:`RawCameraTables`; sc: :class:`~.scene.SceneArrays`.
    :param scratch: this env's :class:`CameraScratch` rows.
    :param out: this env's :class:`~.rig.RawFrames` rows; its ``rgb`` (uint8 [H, W, 3]),
        ``label`` (uint8 [H, W], 1 = traversable, the FPV's definition) and ``semantic``
        (uint8 [H, W], :class:`SceneClass` codes) are written.
    """
    label = out.label
    hh, ww = label.shape
    lab = label.reshape(hh * ww)
    cls = out.semantic.reshape(hh * ww)
    flat = out.rgb.reshape(hh * ww, 3)
    _trace_walls(pose, look, ct, sc, scratch)
    _first_hits(pose, ct, sc, scratch, lab)
    _agents(pose, agents, ct, ww, hh, scratch, lab)
    _shade(pose, agents, look, ct, sc, scratch, flat, cls)
    app = look.app
    if int(app[A_WEATHER]) == 3:
        rain_streaks(flat, hh, ww, app, look.seed, look.step, look.lut)
