"""Weather and light in the raw sensors: the camera's fog, rain and night, the LiDAR's.

Camera (linear RGB, per pixel, strengths from the episode's appearance row):

* **fog** and the haze of rain follow Koschmieder's law: a surface at distance d keeps
  ``T = exp(-3 d / V)`` of its colour and takes ``1 - T`` of the fog's (V: the
  meteorological visibility, contrast 5 % at V); the sky is all fog. Sunny days keep a
  faint aerial perspective (V of 0.6-1.5 km);
* **rain**: a wet road (darker, with a Fresnel reflection of the sky that grows at grazing
  angles), lower contrast (colours pulled towards a mid grey), haze, and streaks: thin,
  slanted, light, semi-transparent lines, new ones every frame;
* **night**: low ambient light, the headlights (a soft cone from the robot's front, falling
  as ``1 / (1 + (d / R)^2)``), the street lights' pools (:mod:`.scene`), lit windows and the
  vehicles' lamps (:mod:`.camera`);
* every image: exposure and white balance of the episode, then sensor noise (uniform,
  stronger at night) and a gamma of 2.2 to 8 bits (in :mod:`.camera`'s shading pass).

LiDAR (per point, :func:`lidar_point_weather`): **rain** drops a point with probability
``rain.lidar_dropout`` and replaces it with a spurious near return (class ``NOISE``, range
uniform in ``[spurious_min, spurious_max]``, when nearer than the true return) with
probability ``rain.spurious``, the geometric model's values (:class:`~drlth.sim.sensors.
config.RainConfig`); **fog** leaves a range ``R_f`` per episode (``fog_lidar_range``):
returns fade out over its last 30 % (dropped with a probability rising linearly to 1) and
none come from farther. Every draw hashes (episode seed, step, stream, index).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.sim.sensors.noise import draw, stream_key
from drlth.sim.sensors.raw.appearance import (
    A_HEADLIGHT,
    A_HEADLIGHT_RANGE,
    A_STREAK_ANGLE,
    A_STREAKS,
    STREAM_LIDAR_DROP,
    STREAM_LIDAR_FOG,
    STREAM_LIDAR_SPUR_DIST,
    STREAM_LIDAR_SPURIOUS,
    STREAM_STREAKS,
)

LUT_SIZE = 4096
#: linear [0, 1] in LUT_SIZE steps -> 8-bit with a gamma of 2.2
GAMMA_LUT = np.round(255.0 * np.linspace(0.0, 1.0, LUT_SIZE) ** (1.0 / 2.2)).astype(np.uint8)
GAMMA_LUT.flags.writeable = False

CONTRAST_MID = 0.2  # linear grey that rain pulls colours towards
_HEADLIGHT_Z = 0.7  # [m] height of the headlights
_HEADLIGHT_PITCH = math.radians(3.0)  # their aim below the horizontal
_FOG_FADE = 0.7  # LiDAR returns start to fade at this share of the fog range


class LitPoint(NamedTuple):
    """A surface point that the camera lights (float64 scalars; :func:`headlight` and the
    camera's ``_light``)."""

    nwx: float
    """world-frame unit normal"""
    nwy: float
    nwz: float
    qx: float
    """[m] the point, robot frame"""
    qy: float
    qz: float
    nrx: float
    """robot-frame horizontal normal"""
    nry: float


class Headlights(NamedTuple):
    """The robot's headlights (float64 scalars, from the camera's
    :class:`~.camera.RawCameraTables`)."""

    cam_x: float
    """[m] where they are (the robot's front, the camera's x)"""
    tan_outer: float
    """tan of the beam's horizontal half-angle"""
    tan_inner: float
    """tan of where the beam's soft horizontal edge starts"""


@njit(cache=True, inline="always")
def smoothstep(e0, e1, x):
    t = min(max((x - e0) / (e1 - e0), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


@njit(cache=True, inline="always")
def fog_keep(dist, visibility):
    """Koschmieder transmittance ``exp(-3 d / V)`` (1 in clear air, ``visibility <= 0``)."""
    if visibility <= 0.0:
        return 1.0
    return math.exp(-3.0 * dist / visibility)


@njit(cache=True)
def headlight(app, pt, beams):
    """Headlight illuminance at a :class:`LitPoint`: its robot-frame point q, of normal
    (nrx, nry, nwz); ``beams``: the :class:`Headlights`.

    A low beam: wide (``tan_outer``, ``tan_inner``: the horizontal half-angle and where its
    soft edge starts) and flat (from 2 deg above to 14 deg below its aim, 3 deg down), with
    a weak spill outside; falling as ``1 / (1 + (d / R)^2)``; Lambert with a floor of 0.25.
    """
    cam_x = beams.cam_x
    tan_outer = beams.tan_outer
    tan_inner = beams.tan_inner
    qx = pt.qx
    qy = pt.qy
    qz = pt.qz
    nx = pt.nrx
    ny = pt.nry
    nz = pt.nwz
    if app[A_HEADLIGHT] <= 0.0:
        return 0.0
    vx = qx - cam_x
    if vx <= 0.0:
        return 0.0
    vy = qy
    vz = qz - _HEADLIGHT_Z
    d = math.sqrt(vx * vx + vy * vy + vz * vz) + 1e-9
    side = abs(vy) / vx
    up = -vz / vx - math.tan(_HEADLIGHT_PITCH)  # tan of the angle below the aim (about)
    beam = (
        smoothstep(tan_outer, tan_inner, side)
        * smoothstep(-0.04, 0.0, up)
        * smoothstep(0.26, 0.2, up)
    )
    beam = 0.12 + 0.88 * beam
    r = d / app[A_HEADLIGHT_RANGE]
    lambert = max(0.0, -(vx * nx + vy * ny + vz * nz) / d)
    return app[A_HEADLIGHT] * beam * (0.25 + 0.75 * lambert) / (1.0 + r * r)


@njit(cache=True)
def rain_streaks(rgb, hh, ww, app, seed, step, lut):
    """Draw the frame's rain streaks over the finished image ``rgb`` (uint8 [H*W, 3]).

    A streak is a thin, slanted line of light, blended over the image with its opacity
    (in 8-bit values: the streak is light over light and dark alike, as in a camera).
    """
    n = int(app[A_STREAKS] * ww / 84.0 + 0.5)  # longer streaks on a taller image
    if n <= 0:
        return
    key = stream_key(seed, step, STREAM_STREAKS)
    scale = hh / 84.0
    base = app[A_STREAK_ANGLE]
    top = float(lut.shape[0] - 1)
    for i in range(n):
        u0 = draw(key, 6 * i) * ww
        v0 = draw(key, 6 * i + 1) * hh
        length = (3.0 + 7.0 * draw(key, 6 * i + 2)) * scale
        ang = base + 0.08 * (draw(key, 6 * i + 3) - 0.5)
        alpha = 0.06 + 0.14 * draw(key, 6 * i + 4)
        lum = lut[int(min(0.45 + 0.35 * draw(key, 6 * i + 5), 1.0) * top + 0.5)]
        du = math.sin(ang)
        dv = math.cos(ang)
        for j in range(int(length) + 1):
            uu = int(u0 + j * du)
            vv = int(v0 + j * dv)
            if 0 <= uu < ww and 0 <= vv < hh:
                p = vv * ww + uu
                for ch in range(3):
                    rgb[p, ch] = np.uint8(rgb[p, ch] * (1.0 - alpha) + lum * alpha + 0.5)


@njit(cache=True)
def lidar_weather_keys(seed, step):
    """The frame's keys of the LiDAR weather streams: (fog, dropout, spurious, distance)."""
    return (
        stream_key(seed, step, STREAM_LIDAR_FOG),
        stream_key(seed, step, STREAM_LIDAR_DROP),
        stream_key(seed, step, STREAM_LIDAR_SPURIOUS),
        stream_key(seed, step, STREAM_LIDAR_SPUR_DIST),
    )


@njit(cache=True, inline="always")
def lidar_point_weather(weather, fog_range, slant, index, keys, rain):
    """What weather does to the return at ``slant`` [m] (inf: none) of point ``index``.

    :param keys: from :func:`lidar_weather_keys`.
    :param rain: float64 [4] the rain model (:class:`~.appearance.RawLook`'s): dropout,
        spurious, spurious_min, spurious_max.
    :returns: (kind, slant): kind 0 kept, 1 dropped, 2 replaced by a spurious near return
        at the returned slant range (rain drops also return where the beam found nothing).
    """
    dropout = rain[0]
    spurious = rain[1]
    spur_min = rain[2]
    spur_max = rain[3]
    if weather == 2:  # fog: fades out over the last 30 % of its range
        if slant > fog_range:
            return 1, slant
        r0 = _FOG_FADE * fog_range
        if slant > r0 and draw(keys[0], index) < (slant - r0) / (fog_range - r0):
            return 1, slant
    elif weather == 3:  # rain
        if spurious > 0.0 and draw(keys[2], index) < spurious:
            d = spur_min + (spur_max - spur_min) * draw(keys[3], index)
            if d < slant:
                return 2, d
        if dropout > 0.0 and draw(keys[1], index) < dropout:
            return 1, slant
    return 0, slant
