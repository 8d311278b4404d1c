"""Raw sensors on a World: the label equals the World's own FPV mask, slot classes, the bench."""

import numpy as np
import pytest

from drlth.errors import ConfigError
from drlth.sim.scenario import task_scenario
from drlth.sim.sensors.raw import RawSensorRig, SceneClass, cloud
from drlth.sim.world import World


@pytest.fixture(scope="module")
def world():
    w = World(task_scenario("Town02", 2), 4)
    for e in range(4):
        w.reset_env(e, np.random.default_rng(100 + e))
    rng = np.random.default_rng(0)
    for _ in range(15):
        w.step(rng.uniform([0.5, -0.3], [1.5, 0.3], size=(4, 2)).astype(np.float32))
    return w


def test_label_equals_the_worlds_fpv_mask(world):
    rig = RawSensorRig.from_world(world)
    weather = world.weather.copy()
    world.weather[:] = 0  # the World's FPV mask without its weather noise (sunny, no flips)
    fpv = np.zeros((4, 84, 84), np.uint8)
    world.sense(fpv, np.zeros((4, 64, 64), np.uint8), np.zeros((4, 360), np.float32))
    world.weather[:] = [0, 1, 2, 3]
    f = rig.render_world(world)
    world.weather[:] = weather
    np.testing.assert_array_equal(f.label, fpv)
    assert (fpv.sum(axis=(1, 2)) > 1000).all()


def test_slot_classes_follow_the_worlds_primitive_layout(world):
    sc = world.scenario
    rig = RawSensorRig.from_world(world)
    assert (rig.disc_classes[: sc.pedestrians] == SceneClass.PEDESTRIAN).all()
    assert (rig.disc_classes[sc.pedestrians :] == SceneClass.CYCLIST).all()
    assert len(rig.disc_classes) == world.discs.shape[1]
    nv, npk = sc.vehicles, sc.parked_cars
    assert (rig.box_classes[:nv] == SceneClass.VEHICLE).all()
    assert (rig.box_classes[nv : nv + npk] == SceneClass.PARKED_CAR).all()
    assert (rig.box_classes[nv + npk :] == SceneClass.BARRIER).all()
    assert len(rig.box_classes) == world.boxes.shape[1]
    # every agent point lies on an active primitive of its class
    f = rig.render_world(world)
    for e in range(4):
        pts, lab = cloud(f, e)
        x, y, yaw = world.robot_pose[e]
        c, s = np.cos(yaw), np.sin(yaw)
        wx = x + c * pts[:, 0] - s * pts[:, 1]
        wy = y + s * pts[:, 0] + c * pts[:, 1]
        for k in np.flatnonzero(np.isin(lab, [SceneClass.PEDESTRIAN, SceneClass.CYCLIST])):
            d = world.discs[e][rig.disc_classes == lab[k]]
            gap = np.abs(np.hypot(wx[k] - d[:, 0], wy[k] - d[:, 1]) - d[:, 2])
            top = (np.abs(pts[k, 2] - d[:, 3]) < 1e-4) & (
                np.hypot(wx[k] - d[:, 0], wy[k] - d[:, 1]) <= d[:, 2] + 1e-4
            )
            assert ((d[:, 2] > 0) & ((gap < 0.03) | top)).any()  # within the range noise


def test_bench_hook_reports_the_raw_sensor_rates():
    from drlth.bench.raw_sensors import measure

    r = measure(2, 2)  # drlth bench perception merges this under raw_sensors_*
    rates = [k for k in r if k.endswith(("_per_s", "_per_cpu_s")) and not k.startswith("target")]
    assert len(rates) == 10 and all(r[k] > 0 for k in rates)
    assert all(isinstance(v, (int, float)) for v in r.values())  # flat: numbers only
    assert r["num_envs"] == 2 and r["steps"] == 2 and r["points_per_frame"] == 16 * 1800
    assert (r["image_height"], r["image_width"]) == (84, 84)
    assert r["meets_target"] is False  # the target is for 64 envs
    with pytest.raises(ConfigError, match="raw-envs"):
        measure(0, 2)
