"""The UGV's sensors: LiDAR ranges -> BEV 64x64, camera -> FPV 84x84, weather errors.

Public API: :class:`SensorRig` (``observe``), :class:`SensorConfig`,
:class:`WeatherConfig` and the per-weather configs, :class:`Weather` codes.
Numba kernels live in :mod:`.lidar`, :mod:`.bev`, :mod:`.camera`,
:mod:`.raster` and :mod:`.rig` (never imports torch).
"""

from drlth.sim.sensors.config import (
    WEATHER_NAMES,
    FogConfig,
    NightConfig,
    RainConfig,
    SensorConfig,
    SunnyConfig,
    Weather,
    WeatherConfig,
    weather_table,
)
from drlth.sim.sensors.rig import SensorRig

__all__ = [
    "WEATHER_NAMES",
    "FogConfig",
    "NightConfig",
    "RainConfig",
    "SensorConfig",
    "SensorRig",
    "SunnyConfig",
    "Weather",
    "WeatherConfig",
    "weather_table",
]
