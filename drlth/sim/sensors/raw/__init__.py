"""Raw sensors: an RGB camera (with its label and semantic images) and a VLP-16-like LiDAR.

Torch-free, headless, CPU-only Numba kernels over the simulator's own primitives (a 2.5-D
scene: flat ground by surface class, walls extruded from the void cells, cylinders and
prisms for the agents), with weather and a per-episode look drawn from each environment's
seed. The label image equals the geometric FPV mask of the same state at the FPV's size.
See docs/PERCEPTION.md, "The raw sensors".

Public API: :class:`RawSensorRig` (``from_world``, ``render``, ``render_world``),
:class:`RawFrames`, :class:`RawSensorConfig` and its parts, :class:`SceneClass`,
:func:`cloud`.
"""

from drlth.sim.sensors.raw.config import (
    SCENE_CLASS_NAMES,
    RawCameraConfig,
    RawLidarConfig,
    RawSensorConfig,
    RawWeatherConfig,
    SceneClass,
)
from drlth.sim.sensors.raw.rig import RawFrames, RawSensorRig, cloud, slot_classes

__all__ = [
    "SCENE_CLASS_NAMES",
    "RawCameraConfig",
    "RawFrames",
    "RawLidarConfig",
    "RawSensorConfig",
    "RawSensorRig",
    "RawWeatherConfig",
    "SceneClass",
    "cloud",
    "slot_classes",
]
