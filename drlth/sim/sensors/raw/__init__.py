"""Raw sensors: an RGB camera (with its label and semantic images) and a VLP-16-like LiDAR.

See docs/PERCEPTION.md, "The raw sensors". This first part holds the configuration, the
static scene rasters (:mod:`.scene`) and the per-episode look (:mod:`.appearance`).
"""

from drlth.sim.sensors.raw.config import (
    SCENE_CLASS_NAMES,
    RawCameraConfig,
    RawLidarConfig,
    RawSensorConfig,
    RawWeatherConfig,
    SceneClass,
)

__all__ = [
    "SCENE_CLASS_NAMES",
    "RawCameraConfig",
    "RawLidarConfig",
    "RawSensorConfig",
    "RawWeatherConfig",
    "SceneClass",
]
