"""SensorRig API: outputs always valid (property-based), buffers, errors, config."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drlth.config import load_dataclass
from drlth.errors import ConfigError, MapError, SensorDataError
from drlth.sim.sensors import SensorConfig, SensorRig

_RNG = np.random.default_rng(0)
_DRIVABLE = np.kron(_RNG.random((10, 10)) < 0.6, np.ones((16, 16), bool))
_OCC = ((_RNG.random((160, 160)) < 0.02) & ~_DRIVABLE).astype(np.uint8)
RIG = SensorRig(SensorConfig(), _DRIVABLE, _OCC, (-20.0, -20.0), 0.25)


def _args(e=2, md=3, mb=2):
    return (
        np.zeros((e, 3)),
        np.zeros((e, md, 4), np.float32),
        np.zeros((e, mb, 6), np.float32),
        np.zeros(e, np.int64),
        np.zeros(e, np.uint64),
        np.zeros(e, np.int64),
    )


coord = st.floats(-25.0, 25.0, allow_nan=False)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    x=coord,
    y=coord,
    yaw=st.floats(-10.0, 10.0),
    weather=st.integers(0, 3),
    step=st.integers(0, 2**40),
    at_robot=st.booleans(),
)
def test_outputs_always_binary_and_finite(seed, x, y, yaw, weather, step, at_robot):
    rng = np.random.default_rng(seed)
    discs = np.zeros((1, 12, 4), np.float32)
    discs[0, :, :2] = rng.uniform(-20, 20, (12, 2))
    discs[0, :, 2] = rng.choice([0.0, 0.05, 0.3, 2.0], 12)
    discs[0, :, 3] = rng.uniform(0.0, 3.0, 12)
    boxes = np.zeros((1, 4, 6), np.float32)
    boxes[0, :, :2] = rng.uniform(-20, 20, (4, 2))
    boxes[0, :, 2] = rng.uniform(-4, 4, 4)
    boxes[0, :, 3] = rng.choice([0.0, 0.01, 1.0, 3.0], 4)
    boxes[0, :, 4] = rng.choice([0.0, 0.5, 1.0], 4)
    boxes[0, :, 5] = rng.uniform(0.0, 3.0, 4)
    if at_robot:  # agents exactly on the robot centre and the camera
        discs[0, 0, :3] = (x, y, 0.3)
        boxes[0, 0, :5] = (x + np.cos(yaw) * 1.1, y + np.sin(yaw) * 1.1, 0.0, 0.5, 0.5)
    f, b, r = RIG.observe(
        np.array([[x, y, yaw]]),
        discs,
        boxes,
        np.array([weather]),
        np.array([seed], np.uint64),
        np.array([step]),
    )
    assert set(np.unique(f)) <= {0, 1} and set(np.unique(b)) <= {0, 1}
    assert np.isfinite(r).all() and (r >= 0).all() and (r <= 15.0).all()
    if at_robot and weather != 3:  # rain dropouts report the maximum range
        assert (r == 0).all() and b.sum() == 0


def test_out_buffers_are_written_in_place():
    args = _args(e=3)
    out = RIG.allocate(3)
    out[0][:] = 7
    res = RIG.observe(*args, out=out)
    assert all(a is b for a, b in zip(res, out))
    assert out[0].max() <= 1
    fresh = RIG.observe(*args)
    for a, b in zip(out, fresh):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    "index, bad, msg",
    [
        (0, np.zeros((2, 2)), "pose"),
        (1, np.zeros((2, 3, 3), np.float32), "discs"),
        (2, np.zeros((3, 2, 6), np.float32), "boxes"),
        (3, np.array([0, 4]), "weather"),
        (4, np.zeros(3, np.uint64), "seed"),
        (5, np.array([0, -1]), "step"),
    ],
)
def test_bad_inputs_raise_sensor_data_error(index, bad, msg):
    args = list(_args())
    args[index] = bad
    with pytest.raises(SensorDataError, match=msg):
        RIG.observe(*args)


def test_nan_and_negative_sizes_rejected():
    args = list(_args())
    args[0] = np.array([[0.0, np.nan, 0.0], [0, 0, 0]])
    with pytest.raises(SensorDataError, match="NaN"):
        RIG.observe(*args)
    args = list(_args())
    args[1] = args[1].copy()
    args[1][0, 0, 2] = -1.0
    with pytest.raises(SensorDataError, match=">= 0"):
        RIG.observe(*args)


def test_bad_out_buffer_rejected():
    with pytest.raises(SensorDataError, match="bev"):
        out = RIG.allocate(2)
        RIG.observe(*_args(), out=(out[0], np.zeros((2, 32, 32), np.uint8), out[2]))


def test_config_loads_strictly():
    cfg = load_dataclass(SensorConfig, {"beams": 720, "weather": {"fog": {"visibility": 50}}})
    assert cfg.beams == 720 and cfg.weather.fog.visibility == 50.0
    with pytest.raises(ConfigError, match="unknown"):
        load_dataclass(SensorConfig, {"beamz": 3})
    with pytest.raises(ConfigError, match="probability"):
        load_dataclass(SensorConfig, {"weather": {"rain": {"lidar_dropout": 1.5}}})
    with pytest.raises(ConfigError, match="camera_hfov_deg"):
        SensorConfig(camera_hfov_deg=180.0)


def test_bad_map_rejected():
    with pytest.raises(MapError):
        SensorRig(SensorConfig(), np.ones((4, 4)), np.ones((4, 5)), (0, 0), 0.25)
    with pytest.raises(MapError):
        SensorRig(SensorConfig(), np.ones((4, 4)), np.ones((4, 4)), (0, 0), 0.0)


def test_other_beam_counts_and_image_sizes():
    cfg = SensorConfig(beams=720, bev_size=32, bev_cell=0.9, fpv_width=64, fpv_height=48)
    rig = SensorRig(cfg, np.ones((160, 160), bool), np.zeros((160, 160)), (-20, -20), 0.25)
    disc = np.array([[[0.0, 4.0, 0.5, 1.7]]], np.float32)
    args = list(_args(e=1, md=1, mb=0))
    args[1] = disc
    f, b, r = rig.observe(*args)
    assert f.shape == (1, 48, 64) and b.shape == (1, 32, 32) and r.shape == (1, 720)
    assert r[0, 180] == pytest.approx(3.5, abs=1e-5)  # beam 180 of 720 points left
