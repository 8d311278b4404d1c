"""Configuration of the raw sensors (RGB camera, VLP-16-like LiDAR) and their scene classes.

The camera's pose, field of view and occluder rays are the FPV mask's
(:class:`~drlth.sim.sensors.config.SensorConfig`): the raw camera reuses that camera model
exactly, so its label image can equal the FPV mask. Only what the FPV mask does not have is
configured here: the image size, how far the image sees, the LiDAR, and the appearance and
weather ranges that each episode draws from (docs/PERCEPTION.md, "The raw sensors").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

from drlth.errors import ConfigError


class SceneClass(IntEnum):
    """Class of a camera pixel (semantic image) and of a LiDAR point (point labels)."""

    NONE = 0
    """camera: sky (nothing within ``far``); LiDAR: no return"""
    DRIVABLE = 1
    """ground on a drivable map cell (``TownMap.drivable``: driving, shoulder, parking, junction)"""
    GROUND = 2
    """other ground: sidewalk and kerb, or void ground seen past a building corner"""
    BUILDING = 3
    """a wall extruded from the map's void (non-walkable) cells"""
    VEGETATION = 4
    """a hedge or tree wall: void cells drawn as vegetation (opaque, like a building)"""
    PEDESTRIAN = 5
    CYCLIST = 6
    VEHICLE = 7
    PARKED_CAR = 8
    BARRIER = 9
    NOISE = 10
    """LiDAR only: a spurious return from rain drops"""


#: Names of the :class:`SceneClass` codes, by code.
SCENE_CLASS_NAMES: tuple[str, ...] = tuple(c.name.lower() for c in SceneClass)


def _positive(name: str, value: float) -> None:
    if not (value > 0.0 and math.isfinite(value)):
        raise ConfigError(f"{name} must be a positive finite number, got {value}")


def _range(name: str, lo_hi: tuple[float, float], lo: float = 0.0, hi: float = math.inf) -> None:
    a, b = lo_hi
    if not (lo <= a <= b <= hi and math.isfinite(a) and math.isfinite(b)):
        raise ConfigError(f"{name} must be a range {lo} <= low <= high <= {hi}, got {lo_hi}")


@dataclass(frozen=True)
class RawCameraConfig:
    """The RGB camera: the FPV camera's pose and field of view at any image size."""

    width: int = 84
    """image columns (84: the FPV's; 168 for the teacher)"""
    height: int = 84
    """image rows"""
    occluder_rays: int = 0
    """horizontal rays that find the building walls; 0: the FPV's ``camera_occluder_rays``
    scaled by ``width / fpv_width`` (so 84 columns use the FPV's own rays, which the
    label image's equality with the FPV mask needs)"""
    far: float = 120.0
    """[m] the image sees walls and agents up to this horizontal distance (ground to the
    horizon); beyond is sky. The label image still stops at ``camera_range``, as the FPV."""

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            if getattr(self, name) < 1:
                raise ConfigError(f"raw.camera.{name} must be >= 1, got {getattr(self, name)}")
        if self.occluder_rays < 0:
            raise ConfigError(f"raw.camera.occluder_rays must be >= 0, got {self.occluder_rays}")
        _positive("raw.camera.far", self.far)


@dataclass(frozen=True)
class RawLidarConfig:
    """A VLP-16-like spinning LiDAR: 16 rings over +-15 deg, 0.2 deg azimuth steps."""

    rings: int = 16
    """laser rings, evenly spaced in elevation (index 0 the lowest)"""
    elevation_min_deg: float = -15.0
    """[deg] elevation of the lowest ring (VLP-16: -15)"""
    elevation_max_deg: float = 15.0
    """[deg] elevation of the highest ring (VLP-16: +15)"""
    columns: int = 1800
    """azimuth steps per turn (VLP-16 at 10 Hz: 0.2 deg); column 0 straight ahead, CCW"""
    max_range: float = 15.0
    """[m] points farther than this (along the beam) are dropped, as in the paper"""
    min_range: float = 0.3
    """[m] returns nearer than this are not reported (the sensor's blind zone)"""
    mount_x: float = 0.0
    """[m] sensor ahead of the robot centre"""
    mount_height: float = 1.1
    """[m] optical centre above the ground: on top of the 1.0 m robot body"""
    range_noise: float = 0.02
    """[m] half-width of the uniform range error (VLP-16 datasheet: +-3 cm accuracy)"""

    def __post_init__(self) -> None:
        for name in ("rings", "columns"):
            if getattr(self, name) < 1:
                raise ConfigError(f"raw.lidar.{name} must be >= 1, got {getattr(self, name)}")
        if not (-89.0 < self.elevation_min_deg <= self.elevation_max_deg < 89.0):
            raise ConfigError(
                "raw.lidar elevations must satisfy -89 < min <= max < 89 deg, got "
                f"{self.elevation_min_deg}, {self.elevation_max_deg}"
            )
        _positive("raw.lidar.max_range", self.max_range)
        _positive("raw.lidar.mount_height", self.mount_height)
        if not (0.0 <= self.min_range < self.max_range):
            raise ConfigError(
                f"raw.lidar.min_range must lie in [0, max_range), got {self.min_range}"
            )
        if not (0.0 <= self.range_noise < 1.0):
            raise ConfigError(f"raw.lidar.range_noise must lie in [0, 1) m, got {self.range_noise}")
        if not math.isfinite(self.mount_x):
            raise ConfigError(f"raw.lidar.mount_x must be finite, got {self.mount_x}")


@dataclass(frozen=True)
class RawWeatherConfig:
    """Per-episode ranges of the weather the raw sensors see (each episode draws a value
    uniformly from each range with its seed). The LiDAR's rain dropout and spurious
    returns are the geometric model's (``SensorConfig.weather.rain``)."""

    fog_visibility: tuple[float, float] = (12.0, 35.0)
    """[m] camera: meteorological visibility V of Koschmieder's law, contrast
    ``exp(-3 d / V)`` at distance d (the geometric model's 20 m lies inside)"""
    fog_lidar_range: tuple[float, float] = (7.0, 12.0)
    """[m] LiDAR: the range fog leaves it; returns fade out over the last 30 %"""
    rain_visibility: tuple[float, float] = (80.0, 200.0)
    """[m] camera: the haze of rain (same law as fog)"""
    rain_contrast: tuple[float, float] = (0.6, 0.85)
    """camera: contrast left by rain (colours pulled towards their mean)"""
    rain_streaks: tuple[int, int] = (60, 160)
    """camera: rain streaks per 84x84 frame (their number and length scale with the image)"""
    night_ambient: tuple[float, float] = (0.003, 0.012)
    """camera: ambient light at night (sunny daylight is about 0.35 ambient + 0.8 sun)"""
    headlight_range: tuple[float, float] = (10.0, 16.0)
    """[m] camera at night: distance at which the headlights' light has fallen to a half"""
    headlight_half_angle_deg: float = 40.0
    """[deg] horizontal half-angle of the low beam (soft edge over the last 30 %)"""
    street_light_spacing: float = 28.0
    """[m] street lights along the kerbs, about one per square of this side"""
    street_light_radius: float = 4.5
    """[m] radius at which a street light's pool has fallen to a half"""

    def __post_init__(self) -> None:
        _range("raw.weather.fog_visibility", self.fog_visibility, 0.1)
        _range("raw.weather.fog_lidar_range", self.fog_lidar_range, 0.1)
        _range("raw.weather.rain_visibility", self.rain_visibility, 0.1)
        _range("raw.weather.rain_contrast", self.rain_contrast, 0.0, 1.0)
        _range("raw.weather.rain_streaks", self.rain_streaks, 0, 100000)
        _range("raw.weather.night_ambient", self.night_ambient, 0.0, 1.0)
        _range("raw.weather.headlight_range", self.headlight_range, 0.1)
        if not (0.0 < self.headlight_half_angle_deg < 90.0):
            raise ConfigError(
                "raw.weather.headlight_half_angle_deg must lie in (0, 90), got "
                f"{self.headlight_half_angle_deg}"
            )
        _positive("raw.weather.street_light_spacing", self.street_light_spacing)
        _positive("raw.weather.street_light_radius", self.street_light_radius)


@dataclass(frozen=True)
class RawSensorConfig:
    """The raw sensors: the camera, the LiDAR and the weather they see."""

    camera: RawCameraConfig = field(default_factory=RawCameraConfig)
    lidar: RawLidarConfig = field(default_factory=RawLidarConfig)
    weather: RawWeatherConfig = field(default_factory=RawWeatherConfig)
    building_height: tuple[float, float] = (5.0, 22.0)
    """[m] height range of the buildings (one height per block of ``block_m``)"""
    vegetation_height: tuple[float, float] = (2.0, 4.5)
    """[m] height range of the hedges / tree walls; at least the camera height, so that void
    cells hide the ground behind them as the FPV mask's (infinitely tall) occluders do"""
    vegetation_share: float = 0.2
    """share of the blocks of void cells drawn as vegetation instead of buildings"""
    block_m: float = 12.0
    """[m] side of the square blocks that share one building's height and colour"""

    def __post_init__(self) -> None:
        _range("raw.building_height", self.building_height, 0.1)
        _range("raw.vegetation_height", self.vegetation_height, 0.1)
        if not (0.0 <= self.vegetation_share <= 1.0):
            raise ConfigError(
                f"raw.vegetation_share must lie in [0, 1], got {self.vegetation_share}"
            )
        _positive("raw.block_m", self.block_m)
