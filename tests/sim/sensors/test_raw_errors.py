"""Raw sensors: bad states, buffers and configs give clear errors."""

import numpy as np
import pytest
from sensor_scenes import ORIGIN, RES, random_map

from drlth.errors import ConfigError, MapError, SensorDataError
from drlth.sim.sensors.raw import (
    RawCameraConfig,
    RawLidarConfig,
    RawSensorConfig,
    RawSensorRig,
    RawWeatherConfig,
    SceneClass,
)
from drlth.sim.sensors.raw.scene import scene_arrays


@pytest.fixture(scope="module")
def rig():
    drivable, occ = random_map(np.random.default_rng(0))
    return RawSensorRig.from_rasters(drivable, occ, ORIGIN, RES,
                                     disc_classes=[SceneClass.PEDESTRIAN] * 2,
                                     box_classes=[SceneClass.VEHICLE])  # fmt: skip


def _state(e=2):
    return dict(
        pose=np.zeros((e, 3)),
        discs=np.zeros((e, 2, 4), np.float32),
        boxes=np.zeros((e, 1, 6), np.float32),
        weather=np.zeros(e, np.int64),
        seed=np.zeros(e, np.uint64),
        step=np.zeros(e, np.int64),
    )


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("pose", np.array([[0.0, np.nan, 0.0], [0, 0, 0]]), r"pose holds NaN .* index \[0, 1\]"),
        ("pose", np.array([[0.0, 0.0, np.inf], [0, 0, 0]]), "pose holds NaN or infinite"),
        ("discs", np.full((2, 2, 4), np.nan, np.float32), "discs holds NaN"),
        ("boxes", np.full((2, 1, 6), np.inf, np.float32), "boxes holds NaN or infinite"),
        ("pose", np.zeros((2, 2)), r"pose must have shape \(E, 3\)"),
        ("discs", np.zeros((2, 3, 4), np.float32), r"discs must have shape \(2, 2, 4\)"),
        ("boxes", np.zeros((2, 1, 5), np.float32), r"boxes must have shape \(2, 1, 6\)"),
        ("weather", np.array([0, 4]), "weather codes must be in 0..3"),
        ("weather", np.zeros(3, np.int64), r"weather must have shape \(2,\)"),
        ("step", np.array([0, -1]), "step counters must be >= 0"),
        ("discs", -np.ones((2, 2, 4), np.float32), "radii, box half-sizes and heights"),
    ],
)
def test_bad_state_is_a_clear_error(rig, key, value, match):
    state = _state()
    state[key] = value
    with pytest.raises(SensorDataError, match=match):
        rig.render(**state)


def test_bad_out_buffer(rig):
    out = rig.allocate(2)
    out = out._replace(rgb=np.zeros((2, 84, 84, 3), np.float32))
    with pytest.raises(SensorDataError, match="out buffer rgb must be a C-contiguous uint8"):
        rig.render(**_state(), out=out)
    out = rig.allocate(3)
    with pytest.raises(SensorDataError, match=r"shape \(2, 84, 84, 3\)"):
        rig.render(**_state(), out=out)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: RawCameraConfig(width=0), "raw.camera.width must be >= 1"),
        (lambda: RawCameraConfig(far=float("nan")), "raw.camera.far must be a positive"),
        (lambda: RawLidarConfig(rings=0), "raw.lidar.rings must be >= 1"),
        (lambda: RawLidarConfig(elevation_min_deg=20), "elevations must satisfy"),
        (lambda: RawLidarConfig(min_range=20.0), "min_range must lie in"),
        (lambda: RawLidarConfig(range_noise=-0.1), "range_noise must lie in"),
        (lambda: RawWeatherConfig(fog_visibility=(30.0, 10.0)), "fog_visibility must be a range"),
        (lambda: RawWeatherConfig(rain_contrast=(0.5, 1.5)), "rain_contrast must be a range"),
        (lambda: RawSensorConfig(vegetation_share=2.0), "vegetation_share must lie in"),
    ],
)
def test_bad_config_is_a_clear_error(make, match):
    with pytest.raises(ConfigError, match=match):
        make()


def test_walls_lower_than_the_camera_are_refused():
    drivable, occ = random_map(np.random.default_rng(0))
    cfg = RawSensorConfig(vegetation_height=(1.0, 2.0))
    with pytest.raises(ConfigError, match="at least as tall as the camera"):
        RawSensorRig.from_rasters(drivable, occ, ORIGIN, RES, cfg)


def test_bad_slot_classes_and_maps():
    drivable, occ = random_map(np.random.default_rng(0))
    with pytest.raises(ConfigError, match="not agent classes: \\[3\\]"):
        RawSensorRig.from_rasters(drivable, occ, ORIGIN, RES, disc_classes=[SceneClass.BUILDING])
    kw = dict(block_m=12.0, street_light_spacing=20.0, street_light_radius=7.0)
    with pytest.raises(MapError, match="non-empty uint8"):
        scene_arrays(np.zeros((0, 4), np.uint8), ORIGIN, RES, **kw)
    with pytest.raises(MapError, match="codes above 5"):
        scene_arrays(np.full((4, 4), 9, np.uint8), ORIGIN, RES, **kw)
    with pytest.raises(MapError, match="origin must be 2 finite"):
        scene_arrays(np.zeros((4, 4), np.uint8), (np.nan, 0.0), RES, **kw)
    with pytest.raises(MapError, match="resolution must be a positive"):
        scene_arrays(np.zeros((4, 4), np.uint8), ORIGIN, 0.0, **kw)
