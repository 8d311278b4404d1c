"""The per-episode look of the scene, drawn from each environment's seed.

Every environment's episode seed (``World.seed``) fixes one appearance row
(:func:`appearance`, ``float64 [N_APPEARANCE]``, indices ``A_*``): sky, ground and paint
colours, texture strength, sun direction and strength, ambient light, white balance and
exposure, sensor noise, and the weather's strength (fog visibility, rain contrast and
streaks, wet road, street lights and headlights at night, the LiDAR's range in fog). Per
block of void cells the seed also fixes a building's (or a hedge's) height and colour
(:func:`block_info`), and per agent slot its colours (:func:`instance_colour`). All of it
is a counter-based hash of the seed (:mod:`drlth.sim.sensors.noise`), so the same seed
gives the same look in any batch, and a new episode a new one: a network trained on these
images cannot memorise one look.

Colours are linear RGB in [0, 1]; the camera applies the gain, noise and a gamma of 2.2
at the end (:mod:`drlth.sim.sensors.raw.weather`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.sim.rng import mix64
from drlth.sim.sensors.noise import draw, stream_key
from drlth.sim.sensors.raw.config import RawSensorConfig, SceneClass

# random streams (the geometric sensors use 1-5)
STREAM_APPEARANCE = 101
STREAM_BLOCK = 102
STREAM_INSTANCE = 103
STREAM_TEXTURE = 104
STREAM_PIXEL_NOISE = 105
STREAM_STREAKS = 106
STREAM_LIDAR_DROP = 107
STREAM_LIDAR_SPURIOUS = 108
STREAM_LIDAR_SPUR_DIST = 109
STREAM_LIDAR_NOISE = 110
STREAM_LIDAR_FOG = 111
STREAM_WINDOWS = 112

# the appearance row (3 entries for a colour)
A_SKY_TOP = 0
A_SKY_HORIZON = 3
A_GROUND = 6  # N_MATERIALS colours, in M_* order: 6 .. 26
A_WHITE = 27
A_YELLOW = 30
A_FOG = 33  # colour of fog or haze
A_SUN = 36  # unit vector towards the sun, world frame
A_SUN_LIGHT = 39
A_AMBIENT = 40
A_GAIN = 41  # white balance times exposure
A_NOISE = 44  # sensor noise: half-width of the uniform error
A_TEXTURE = 45  # fine (per cell) texture contrast
A_TEXTURE_COARSE = 46  # coarse (2 m patches) texture contrast
A_VISIBILITY = 47  # [m] Koschmieder visibility of fog or rain haze; 0: clear air
A_CONTRAST = 48  # contrast left by rain (1: none lost)
A_STREAKS = 49  # rain streaks per 84x84 frame
A_STREAK_ANGLE = 50  # [rad] slant of the streaks (wind)
A_WET = 51  # 0 dry .. 1 wet road
A_STREET = 52  # street-light strength
A_STREET_COLOUR = 53
A_HEADLIGHT = 56  # headlight strength
A_HEADLIGHT_RANGE = 57  # [m]
A_LIDAR_RANGE = 58  # [m] the LiDAR's range left by fog (its max range otherwise)
A_WINDOWS_LIT = 59  # share of lit windows at night
A_PAINT_WEAR = 60  # how worn the paint is (0 new .. 1)
A_WEATHER = 61
N_APPEARANCE = 62

# weather-range table (weather_ranges): one row of floats from RawSensorConfig
W_FOG_VIS = 0
W_FOG_LIDAR = 2
W_RAIN_VIS = 4
W_RAIN_CONTRAST = 6
W_RAIN_STREAKS = 8
W_NIGHT_AMBIENT = 10
W_HEADLIGHT_RANGE = 12
W_LIDAR_MAX = 14
W_BUILDING_H = 15
W_VEGETATION_H = 17
W_VEGETATION_SHARE = 19
N_WEATHER_RANGES = 20


_BUILDING = int(SceneClass.BUILDING)
_VEGETATION = int(SceneClass.VEGETATION)
_PEDESTRIAN = int(SceneClass.PEDESTRIAN)
_CYCLIST = int(SceneClass.CYCLIST)
_BARRIER = int(SceneClass.BARRIER)


def _frozen(a) -> np.ndarray:
    a = np.asarray(a, np.float64)
    a.flags.writeable = False
    return a


# base colours (linear RGB); each episode scales and tints them
GROUND_BASE = _frozen(
    [
        [0.10, 0.12, 0.06],  # M_VOID: earth / grass
        [0.16, 0.16, 0.17],  # M_ROAD: asphalt
        [0.20, 0.19, 0.18],  # M_SHOULDER
        [0.42, 0.40, 0.36],  # M_SIDEWALK
        [0.19, 0.19, 0.21],  # M_PARKING
        [0.15, 0.15, 0.16],  # M_JUNCTION
        [0.58, 0.57, 0.54],  # M_KERB
    ]
)
SIDEWALK_TINTS = _frozen(
    [[1.0, 1.0, 1.0], [1.15, 0.95, 0.8], [0.95, 0.85, 0.85], [0.85, 0.9, 1.0], [1.1, 1.05, 0.9]]
)
FACADES = _frozen(
    [
        [0.40, 0.40, 0.38],  # concrete
        [0.42, 0.16, 0.10],  # brick
        [0.60, 0.50, 0.36],  # sandstone
        [0.72, 0.72, 0.70],  # white render
        [0.18, 0.18, 0.20],  # dark cladding
        [0.28, 0.33, 0.40],  # blue-grey
        [0.58, 0.42, 0.18],  # ochre
        [0.55, 0.30, 0.25],  # terracotta
    ]
)
CLOTHES = _frozen(
    [
        [0.05, 0.05, 0.06], [0.08, 0.12, 0.30], [0.55, 0.55, 0.55], [0.60, 0.08, 0.06],
        [0.06, 0.30, 0.10], [0.70, 0.60, 0.30], [0.35, 0.15, 0.40], [0.85, 0.85, 0.80],
        [0.80, 0.40, 0.05], [0.15, 0.35, 0.60], [0.30, 0.20, 0.12], [0.75, 0.20, 0.45],
    ]
)  # fmt: skip
SKIN = _frozen([[0.80, 0.55, 0.42], [0.60, 0.38, 0.25], [0.35, 0.20, 0.12], [0.90, 0.70, 0.58]])
CAR_PAINT = _frozen(
    [
        [0.02, 0.02, 0.02], [0.80, 0.80, 0.80], [0.45, 0.46, 0.48], [0.50, 0.04, 0.03],
        [0.03, 0.08, 0.35], [0.75, 0.55, 0.05], [0.05, 0.25, 0.10], [0.25, 0.25, 0.28],
        [0.60, 0.25, 0.05], [0.20, 0.10, 0.35],
    ]
)  # fmt: skip


def weather_ranges(cfg: RawSensorConfig) -> np.ndarray:
    """The config's per-episode ranges as the kernels' float row ``W_*``."""
    w = cfg.weather
    row = np.zeros(N_WEATHER_RANGES, np.float64)
    row[W_FOG_VIS : W_FOG_VIS + 2] = w.fog_visibility
    row[W_FOG_LIDAR : W_FOG_LIDAR + 2] = w.fog_lidar_range
    row[W_RAIN_VIS : W_RAIN_VIS + 2] = w.rain_visibility
    row[W_RAIN_CONTRAST : W_RAIN_CONTRAST + 2] = w.rain_contrast
    row[W_RAIN_STREAKS : W_RAIN_STREAKS + 2] = w.rain_streaks
    row[W_NIGHT_AMBIENT : W_NIGHT_AMBIENT + 2] = w.night_ambient
    row[W_HEADLIGHT_RANGE : W_HEADLIGHT_RANGE + 2] = w.headlight_range
    row[W_LIDAR_MAX] = cfg.lidar.max_range
    row[W_BUILDING_H : W_BUILDING_H + 2] = cfg.building_height
    row[W_VEGETATION_H : W_VEGETATION_H + 2] = cfg.vegetation_height
    row[W_VEGETATION_SHARE] = cfg.vegetation_share
    return row


class RawLook(NamedTuple):
    """What one environment's frame is drawn from: its episode seed and step, its look and
    the rig's weather models (the camera and the LiDAR read the fields they need)."""

    seed: np.uint64
    """uint64 episode seed (the look of the episode and every draw)"""
    step: np.int64
    """int64 step counter (a new frame of noise, streaks and rain returns each step)"""
    app: np.ndarray
    """float64 [N_APPEARANCE] the episode's look (:func:`appearance`)"""
    wr: np.ndarray
    """float64 [N_WEATHER_RANGES] the weather ranges (:func:`weather_ranges`)"""
    lut: np.ndarray
    """uint8 [LUT_SIZE] the camera's gamma table (:data:`~.weather.GAMMA_LUT`)"""
    rain: np.ndarray
    """float64 [4] the LiDAR's rain model: dropout, spurious, spurious_min, spurious_max"""


@njit(cache=True, inline="always")
def _between(key, i, lo, hi):
    return lo + (hi - lo) * draw(key, i)


@njit(cache=True, inline="always")
def _set3(out, at, r, g, b):
    out[at] = r
    out[at + 1] = g
    out[at + 2] = b


@njit(cache=True)
def appearance(seed, weather, wr, out):
    """Fill ``out`` (float64 [N_APPEARANCE]) with the look of the episode of ``seed``.

    :param seed: uint64 episode seed; weather: int code (sunny 0, night 1, fog 2, rain 3).
    :param wr: float64 [N_WEATHER_RANGES] from :func:`weather_ranges`.
    """
    key = stream_key(seed, 0, STREAM_APPEARANCE)
    out[:] = 0.0
    out[A_WEATHER] = weather
    # ground: per-material brightness and a common tint; the sidewalk from a paving palette
    tint_r = _between(key, 0, 0.92, 1.08)
    tint_b = _between(key, 1, 0.92, 1.08)
    gain = _between(key, 2, 0.75, 1.3)
    pave = int(draw(key, 3) * SIDEWALK_TINTS.shape[0])
    for m in range(GROUND_BASE.shape[0]):
        k = _between(key, 10 + m, 0.8, 1.2) * gain
        tr = tint_r
        tg = 1.0
        tb = tint_b
        if m == 3 or m == 6:  # sidewalk and kerb: paving colour
            tr *= SIDEWALK_TINTS[pave, 0]
            tg *= SIDEWALK_TINTS[pave, 1]
            tb *= SIDEWALK_TINTS[pave, 2]
        if m == 0:  # void ground: grass or earth
            g = draw(key, 20)
            tr *= 1.0 + 0.8 * g
            tb *= 0.8
        _set3(out, A_GROUND + 3 * m, GROUND_BASE[m, 0] * k * tr, GROUND_BASE[m, 1] * k * tg,
              GROUND_BASE[m, 2] * k * tb)  # fmt: skip
    w = _between(key, 21, 0.55, 0.85)
    _set3(out, A_WHITE, w, w, w * _between(key, 22, 0.95, 1.02))
    _set3(out, A_YELLOW, _between(key, 23, 0.6, 0.8), _between(key, 24, 0.42, 0.55), 0.05)
    out[A_PAINT_WEAR] = _between(key, 25, 0.0, 0.6)
    out[A_TEXTURE] = _between(key, 26, 0.03, 0.14)
    out[A_TEXTURE_COARSE] = _between(key, 27, 0.02, 0.12)
    wb_r = _between(key, 28, 0.93, 1.07)
    wb_b = _between(key, 29, 0.93, 1.07)
    exposure = _between(key, 30, 0.85, 1.15)
    _set3(out, A_GAIN, exposure * wb_r, exposure, exposure * wb_b)
    out[A_NOISE] = _between(key, 31, 0.004, 0.015)
    az = _between(key, 32, -math.pi, math.pi)
    el = math.radians(_between(key, 33, 20.0, 70.0))
    _set3(out, A_SUN, math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))
    out[A_LIDAR_RANGE] = wr[W_LIDAR_MAX]
    out[A_CONTRAST] = 1.0
    out[A_STREAK_ANGLE] = _between(key, 34, -0.35, 0.35)
    out[A_WINDOWS_LIT] = _between(key, 35, 0.15, 0.5)
    out[A_STREET] = 0.0
    sky_k = _between(key, 36, 0.85, 1.15)
    if weather == 0:  # sunny
        out[A_AMBIENT] = _between(key, 40, 0.25, 0.4)
        out[A_SUN_LIGHT] = _between(key, 41, 0.6, 0.9)
        _set3(out, A_SKY_TOP, 0.10 * sky_k, 0.25 * sky_k, _between(key, 42, 0.6, 0.9))
        h = _between(key, 43, 0.55, 0.8)
        _set3(out, A_SKY_HORIZON, h * 0.85, h * 0.95, h)
        _set3(out, A_FOG, h * 0.85, h * 0.95, h)
        out[A_VISIBILITY] = _between(key, 44, 600.0, 1500.0)  # a little aerial perspective
    elif weather == 1:  # night
        out[A_AMBIENT] = _between(key, 40, wr[W_NIGHT_AMBIENT], wr[W_NIGHT_AMBIENT + 1])
        out[A_SUN_LIGHT] = 0.0
        _set3(out, A_SKY_TOP, 0.004, 0.005, 0.012 * sky_k)
        glow = _between(key, 43, 0.015, 0.05)
        _set3(out, A_SKY_HORIZON, glow * 1.2, glow, glow * 0.7)
        _set3(out, A_FOG, glow, glow, glow)
        out[A_NOISE] *= 2.5  # high gain in the dark
        out[A_STREET] = _between(key, 45, 0.3, 0.7)
        if draw(key, 46) < 0.5:  # sodium or LED lamps
            _set3(out, A_STREET_COLOUR, 1.0, 0.68, 0.32)
        else:
            _set3(out, A_STREET_COLOUR, 0.92, 0.95, 1.0)
        out[A_HEADLIGHT] = _between(key, 47, 0.7, 1.3)
        out[A_HEADLIGHT_RANGE] = _between(key, 48, wr[W_HEADLIGHT_RANGE], wr[W_HEADLIGHT_RANGE + 1])
    elif weather == 2:  # fog
        out[A_AMBIENT] = _between(key, 40, 0.45, 0.65)
        out[A_SUN_LIGHT] = _between(key, 41, 0.05, 0.2)
        f = _between(key, 42, 0.5, 0.75)
        fb = _between(key, 43, 1.0, 1.08)
        _set3(out, A_FOG, f, f, f * fb)
        _set3(out, A_SKY_TOP, f, f, f * fb)
        _set3(out, A_SKY_HORIZON, f, f, f * fb)
        out[A_VISIBILITY] = _between(key, 44, wr[W_FOG_VIS], wr[W_FOG_VIS + 1])
        out[A_LIDAR_RANGE] = min(
            wr[W_LIDAR_MAX], _between(key, 45, wr[W_FOG_LIDAR], wr[W_FOG_LIDAR + 1])
        )
    else:  # rain
        out[A_AMBIENT] = _between(key, 40, 0.3, 0.45)
        out[A_SUN_LIGHT] = _between(key, 41, 0.0, 0.12)
        g = _between(key, 42, 0.32, 0.45)
        _set3(out, A_SKY_TOP, g * 0.9, g * 0.95, g)
        _set3(out, A_SKY_HORIZON, g * 1.25, g * 1.3, g * 1.35)
        _set3(out, A_FOG, g * 1.2, g * 1.25, g * 1.3)
        out[A_VISIBILITY] = _between(key, 44, wr[W_RAIN_VIS], wr[W_RAIN_VIS + 1])
        out[A_CONTRAST] = _between(key, 45, wr[W_RAIN_CONTRAST], wr[W_RAIN_CONTRAST + 1])
        out[A_STREAKS] = _between(key, 46, wr[W_RAIN_STREAKS], wr[W_RAIN_STREAKS + 1])
        out[A_WET] = _between(key, 47, 0.5, 1.0)


@njit(cache=True)
def block_info(seed, col, row, block, wr):
    """The building or hedge of the block holding cell (row, col).

    :returns: (class, height [m], r, g, b, reflectivity): class ``SceneClass.BUILDING`` or
        ``VEGETATION``; reflectivity is the LiDAR's (0..1).
    """
    bx = col // block if col >= 0 else -((-col - 1) // block) - 1
    by = row // block if row >= 0 else -((-row - 1) // block) - 1
    key = stream_key(seed, 0, STREAM_BLOCK)
    h = mix64(key ^ (np.uint64(bx & 0xFFFFFFFF) << np.uint64(32)) ^ np.uint64(by & 0xFFFFFFFF))
    if draw(h, 0) < wr[W_VEGETATION_SHARE]:
        height = wr[W_VEGETATION_H] + (wr[W_VEGETATION_H + 1] - wr[W_VEGETATION_H]) * draw(h, 1)
        k = 0.7 + 0.6 * draw(h, 2)
        return (_VEGETATION, height, 0.06 * k, 0.2 * k * (0.8 + 0.4 * draw(h, 3)),
                0.04 * k, 0.2 + 0.15 * draw(h, 4))  # fmt: skip
    height = wr[W_BUILDING_H] + (wr[W_BUILDING_H + 1] - wr[W_BUILDING_H]) * draw(h, 1)
    f = int(draw(h, 2) * FACADES.shape[0])
    k = 0.8 + 0.4 * draw(h, 3)
    return (_BUILDING, height, FACADES[f, 0] * k, FACADES[f, 1] * k, FACADES[f, 2] * k,
            0.2 + 0.3 * draw(h, 4))  # fmt: skip


@njit(cache=True)
def instance_colour(seed, cls, slot, part):
    """Colour ``part`` (0, 1, 2: e.g. trousers, shirt, skin) of agent ``slot`` of class ``cls``.

    :returns: (r, g, b) linear.
    """
    key = stream_key(seed, cls, STREAM_INSTANCE)
    h = mix64(key + np.uint64(slot) * np.uint64(0x9E3779B97F4A7C15))
    k = 0.8 + 0.4 * draw(h, 10 + part)
    if cls == _PEDESTRIAN or cls == _CYCLIST:
        if part == 2:
            i = int(draw(h, 2) * SKIN.shape[0])
            return SKIN[i, 0] * k, SKIN[i, 1] * k, SKIN[i, 2] * k
        i = int(draw(h, part) * CLOTHES.shape[0])
        return CLOTHES[i, 0] * k, CLOTHES[i, 1] * k, CLOTHES[i, 2] * k
    if cls == _BARRIER:
        if part == 0:
            return 0.55 * k, 0.03, 0.02
        return 0.75 * k, 0.75 * k, 0.72 * k
    i = int(draw(h, 0) * CAR_PAINT.shape[0])  # vehicles, parked cars
    return CAR_PAINT[i, 0] * k, CAR_PAINT[i, 1] * k, CAR_PAINT[i, 2] * k


@njit(cache=True, inline="always")
def cell_noise(key, col, row):
    """A uniform in [-1, 1) per (col, row) of a stream: the texture of a cell."""
    h = mix64(key ^ (np.uint64(col & 0xFFFFFFFF) << np.uint64(32)) ^ np.uint64(row & 0xFFFFFFFF))
    return float(h >> np.uint64(11)) * (2.0 / 9007199254740992.0) - 1.0
