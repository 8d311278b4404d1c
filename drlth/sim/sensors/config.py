"""Sensor configuration and the weather / perception-error models.

The simulator renders the masks that the paper's perception networks would
output (ERFNet on RGB -> FPV, CADNet on the LiDAR cloud -> BEV) and stands in
for their errors with the simple, documented models below. Each weather has
its own frozen dataclass; :func:`weather_table` packs them into one generic
parameter row per weather code for the Numba kernels.

Generic model (per weather code ``w``; ``s`` = horizontal distance [m] from the
camera to the ground point a pixel sees):

* camera miss (a free-ground pixel reported as 0):
  ``p_miss(s) = miss_max * (1 - exp(-max(s - miss_start, 0) / miss_scale))``;
* label flip (0 <-> 1) of any FPV pixel / BEV cell with probability ``flip``;
* LiDAR beam dropout with probability ``dropout`` (the beam returns nothing:
  the reported range is the maximum range and the BEV sees nothing along it);
* spurious near return with probability ``spurious``: the beam reports a
  return at a distance uniform in ``[spurious_min, spurious_max]`` (when that
  is closer than the true return), which hides the BEV cells behind it.

Why these shapes:

* **sunny**: segmentation nets are near-perfect in daylight; an optional tiny
  label noise (default 0) models residual boundary errors.
* **night**: the headlights light the road up to ``headlight_range``; beyond,
  the image is dark and ERFNet increasingly labels road as non-road, so misses
  grow with distance and saturate at ``max_miss`` over ``fade`` metres.
* **fog**: Koschmieder's law, contrast ``C(s) = exp(-3 s / V)`` (V the
  meteorological visibility, where contrast drops to 5 %). A pixel is missed
  with probability ``1 - C(s)``, i.e. ``miss_max = 1``, ``miss_scale = V / 3``.
  The paper notes that LiDAR stays reliable at close range in fog: the LiDAR
  is untouched by default.
* **rain**: drops scatter LiDAR pulses, losing some returns (dropout) and
  creating false returns close to the sensor (spurious near returns): the BEV
  map degrades. The camera degrades only mildly (wet road reflections): a
  small miss rate that grows slowly with distance.

Every draw is a counter-based hash of (env seed, step, stream, index), so the
corruption is deterministic per (seed, step) and independent of the batch
layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from drlth.errors import ConfigError


class Weather(IntEnum):
    """Weather codes passed to the sensor kernels (one per environment)."""

    SUNNY = 0
    NIGHT = 1
    FOG = 2
    RAIN = 3


WEATHER_NAMES: tuple[str, ...] = ("sunny", "night", "fog", "rain")

# Columns of the packed weather table (see weather_table).
P_MISS_MAX = 0
P_MISS_START = 1  # [m]
P_MISS_SCALE = 2  # [m]
P_CAM_FLIP = 3
P_DROPOUT = 4
P_SPURIOUS = 5
P_SPUR_MIN = 6  # [m]
P_SPUR_MAX = 7  # [m]
P_BEV_FLIP = 8
N_WEATHER_PARAMS = 9


def _prob(name: str, value: float) -> None:
    if not (0.0 <= value <= 1.0):
        raise ConfigError(f"{name} must be a probability in [0, 1], got {value}")


def _positive(name: str, value: float) -> None:
    if not (value > 0.0 and math.isfinite(value)):
        raise ConfigError(f"{name} must be a positive finite number, got {value}")


@dataclass(frozen=True)
class SunnyConfig:
    """Daylight: clean masks, optional tiny label noise."""

    label_flip: float = 0.0
    """probability that an FPV pixel or BEV cell is flipped (0 <-> 1)"""

    def __post_init__(self) -> None:
        _prob("sunny.label_flip", self.label_flip)


@dataclass(frozen=True)
class NightConfig:
    """Night: the camera mask degrades beyond the headlight range."""

    headlight_range: float = 10.0
    """[m] distance lit by the headlights: no misses closer than this"""
    fade: float = 8.0
    """[m] e-folding length of the miss probability beyond the headlight range"""
    max_miss: float = 0.9
    """miss probability far beyond the headlights"""
    label_flip: float = 0.0
    """probability of a flipped FPV pixel / BEV cell"""

    def __post_init__(self) -> None:
        _positive("night.fade", self.fade)
        _prob("night.max_miss", self.max_miss)
        _prob("night.label_flip", self.label_flip)
        if self.headlight_range < 0:
            raise ConfigError(f"night.headlight_range must be >= 0, got {self.headlight_range}")


@dataclass(frozen=True)
class FogConfig:
    """Fog: camera contrast falls as exp(-3 s / visibility) (Koschmieder)."""

    visibility: float = 20.0
    """[m] meteorological visibility (contrast 5 % at this distance)"""
    lidar_dropout: float = 0.0
    """probability that a LiDAR beam is lost (LiDAR is reliable in fog by default)"""
    label_flip: float = 0.0
    """probability of a flipped FPV pixel / BEV cell"""

    def __post_init__(self) -> None:
        _positive("fog.visibility", self.visibility)
        _prob("fog.lidar_dropout", self.lidar_dropout)
        _prob("fog.label_flip", self.label_flip)


@dataclass(frozen=True)
class RainConfig:
    """Rain: LiDAR dropout and spurious near returns; mild camera misses."""

    lidar_dropout: float = 0.1
    """probability that a LiDAR beam returns nothing"""
    spurious: float = 0.05
    """probability of a false return from rain drops close to the sensor"""
    spurious_min: float = 0.5
    """[m] nearest spurious return"""
    spurious_max: float = 4.0
    """[m] farthest spurious return"""
    camera_max_miss: float = 0.3
    """camera miss probability far away"""
    camera_miss_scale: float = 60.0
    """[m] e-folding length of the camera miss probability"""
    label_flip: float = 0.0
    """probability of a flipped FPV pixel / BEV cell"""

    def __post_init__(self) -> None:
        _prob("rain.lidar_dropout", self.lidar_dropout)
        _prob("rain.spurious", self.spurious)
        _prob("rain.camera_max_miss", self.camera_max_miss)
        _prob("rain.label_flip", self.label_flip)
        _positive("rain.camera_miss_scale", self.camera_miss_scale)
        if not (0.0 <= self.spurious_min <= self.spurious_max):
            raise ConfigError(
                "rain.spurious_min and spurious_max must satisfy 0 <= min <= max, got "
                f"{self.spurious_min}, {self.spurious_max}"
            )


@dataclass(frozen=True)
class WeatherConfig:
    """Parameters of the four weather models (see the module docstring)."""

    sunny: SunnyConfig = field(default_factory=SunnyConfig)
    night: NightConfig = field(default_factory=NightConfig)
    fog: FogConfig = field(default_factory=FogConfig)
    rain: RainConfig = field(default_factory=RainConfig)


def weather_table(cfg: WeatherConfig) -> np.ndarray:
    """Pack the weather models into the generic kernel table.

    :returns: float64 [4, N_WEATHER_PARAMS], row = weather code, columns ``P_*``.
    """
    t = np.zeros((len(Weather), N_WEATHER_PARAMS), np.float64)
    t[:, P_MISS_SCALE] = 1.0
    t[Weather.SUNNY, P_CAM_FLIP] = cfg.sunny.label_flip
    t[Weather.SUNNY, P_BEV_FLIP] = cfg.sunny.label_flip
    n = cfg.night
    t[Weather.NIGHT, [P_MISS_MAX, P_MISS_START, P_MISS_SCALE]] = (
        n.max_miss,
        n.headlight_range,
        n.fade,
    )
    t[Weather.NIGHT, [P_CAM_FLIP, P_BEV_FLIP]] = n.label_flip
    f = cfg.fog
    t[Weather.FOG, [P_MISS_MAX, P_MISS_START, P_MISS_SCALE]] = (1.0, 0.0, f.visibility / 3.0)
    t[Weather.FOG, P_DROPOUT] = f.lidar_dropout
    t[Weather.FOG, [P_CAM_FLIP, P_BEV_FLIP]] = f.label_flip
    r = cfg.rain
    t[Weather.RAIN, [P_MISS_MAX, P_MISS_START, P_MISS_SCALE]] = (
        r.camera_max_miss,
        0.0,
        r.camera_miss_scale,
    )
    t[Weather.RAIN, [P_DROPOUT, P_SPURIOUS, P_SPUR_MIN, P_SPUR_MAX]] = (
        r.lidar_dropout,
        r.spurious,
        r.spurious_min,
        r.spurious_max,
    )
    t[Weather.RAIN, [P_CAM_FLIP, P_BEV_FLIP]] = r.label_flip
    return t


def camera_miss_probability(table: np.ndarray, weather: int, s: np.ndarray) -> np.ndarray:
    """p_miss(s) of the generic camera model (the documented formula), vectorised.

    :param table: from :func:`weather_table`.
    :param s: [m] horizontal distances from the camera, any shape.
    """
    row = table[weather]
    s = np.asarray(s, np.float64)
    return row[P_MISS_MAX] * (
        1.0 - np.exp(-np.maximum(s - row[P_MISS_START], 0.0) / row[P_MISS_SCALE])
    )


@dataclass(frozen=True)
class SensorConfig:
    """Geometry of the LiDAR, the BEV map and the camera (DESIGN.md section 4).

    Frames: robot frame x forward, y left, z up, origin at the robot centre on
    the ground.
    """

    beams: int = 360
    """LiDAR beams over 360 deg; beam 0 straight ahead, counter-clockwise"""
    lidar_range: float = 15.0
    """[m] LiDAR maximum range (the paper keeps points within 15 m)"""
    bev_size: int = 64
    """BEV map side [cells]"""
    bev_cell: float = 30.0 / 64.0
    """[m] BEV cell side (64 cells cover 30 m x 30 m)"""
    fpv_width: int = 84
    """FPV image columns"""
    fpv_height: int = 84
    """FPV image rows"""
    camera_hfov_deg: float = 90.0
    """[deg] horizontal field of view (square pixels, so 90 deg vertical at 84x84)"""
    camera_x: float = 1.1
    """[m] camera mount ahead of the robot centre (front edge of the 2.2 m robot)"""
    camera_y: float = 0.0
    """[m] camera mount to the left of the robot centre"""
    camera_height: float = 1.2
    """[m] camera height above the ground (paper: 1.2 m)"""
    camera_pitch_deg: float = 10.0
    """[deg] downward tilt (paper: 10 deg)"""
    camera_range: float = 40.0
    """[m] ground farther than this from the camera is reported as 0"""
    camera_occluder_rays: int = 256
    """horizontal rays from the camera used to find building (occluder) edges"""
    weather: WeatherConfig = field(default_factory=WeatherConfig)
    """weather / perception-error models"""

    def __post_init__(self) -> None:
        for name in ("beams", "bev_size", "fpv_width", "fpv_height", "camera_occluder_rays"):
            v = getattr(self, name)
            if v < 1:
                raise ConfigError(f"sensors.{name} must be >= 1, got {v}")
        for name in ("lidar_range", "bev_cell", "camera_height", "camera_range"):
            _positive(f"sensors.{name}", getattr(self, name))
        if not (0.0 < self.camera_hfov_deg < 180.0):
            raise ConfigError(
                f"sensors.camera_hfov_deg must lie in (0, 180), got {self.camera_hfov_deg}"
            )
        if not (-89.0 < self.camera_pitch_deg < 89.0):
            raise ConfigError(
                f"sensors.camera_pitch_deg must lie in (-89, 89), got {self.camera_pitch_deg}"
            )
