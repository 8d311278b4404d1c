"""Weather / perception errors: deterministic per (seed, step), shaped as documented."""

import math

import numpy as np
import pytest

from drlth.sim.sensors import SensorConfig, SensorRig, Weather, WeatherConfig
from drlth.sim.sensors.config import FogConfig, camera_miss_probability, weather_table

CFG = SensorConfig()
E = 48


@pytest.fixture(scope="module")
def rig():
    return SensorRig(CFG, np.ones((400, 400), bool), np.zeros((400, 400)), (-50.0, -50.0), 0.25)


@pytest.fixture(scope="module")
def scene():
    rng = np.random.default_rng(5)
    discs = np.zeros((E, 20, 4), np.float32)
    discs[:, :, :2] = rng.uniform(-14, 14, (E, 20, 2))
    discs[:, :, 2] = 0.3
    discs[:, :, 3] = 1.7
    discs[np.hypot(discs[..., 0], discs[..., 1]) < 2.0, 2] = 0
    pose = np.zeros((E, 3))
    return pose, discs, np.zeros((E, 0, 6), np.float32)


def _obs(rig, scene, weather, seed=None, step=0):
    pose, discs, boxes = scene
    seed = np.arange(E, dtype=np.uint64) * 7919 + 1 if seed is None else seed
    return rig.observe(
        pose, discs, boxes, np.full(E, int(weather)), seed, np.full(E, step, np.int64)
    )


def test_sunny_is_clean_by_default(rig, scene):
    f, b, r = _obs(rig, scene, Weather.SUNNY)
    f2, b2, r2 = _obs(rig, scene, Weather.SUNNY, step=3)
    np.testing.assert_array_equal(f, f2)
    np.testing.assert_array_equal(b, b2)
    np.testing.assert_array_equal(r, r2)


@pytest.mark.parametrize("w", [Weather.NIGHT, Weather.FOG, Weather.RAIN])
def test_deterministic_per_seed_and_step(rig, scene, w):
    a = _obs(rig, scene, w, step=4)
    b = _obs(rig, scene, w, step=4)
    c = _obs(rig, scene, w, step=5)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert any(not np.array_equal(x, y) for x, y in zip(a, c))


def test_output_does_not_depend_on_the_batch_slot(rig, scene):
    pose, discs, boxes = scene
    seed = np.arange(E, dtype=np.uint64) + 100
    w = np.full(E, int(Weather.RAIN))
    step = np.full(E, 9)
    f, b, r = rig.observe(pose, discs, boxes, w, seed, step)
    perm = np.random.default_rng(0).permutation(E)
    f2, b2, r2 = rig.observe(pose[perm], discs[perm], boxes[perm], w, seed[perm], step)
    np.testing.assert_array_equal(f2, f[perm])
    np.testing.assert_array_equal(b2, b[perm])
    np.testing.assert_array_equal(r2, r[perm])


def _pixel_distance(rig):
    t = rig.cam_tables
    return t.s.reshape(CFG.fpv_height, CFG.fpv_width), t.valid.reshape(84, 84).astype(bool)


@pytest.mark.parametrize("w", [Weather.FOG, Weather.NIGHT, Weather.RAIN])
def test_camera_misses_follow_the_documented_law(rig, scene, w):
    clean, _, _ = _obs(rig, scene, Weather.SUNNY)
    noisy, _, _ = _obs(rig, scene, w)
    assert (noisy <= clean).all()  # misses only: no ground invented
    s, _ = _pixel_distance(rig)
    table = weather_table(CFG.weather)
    edges = [0, 5, 10, 15, 20, 30, 40]
    rates = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (clean == 1) & (s[None] >= lo) & (s[None] < hi)
        n = int(m.sum())
        assert n > 500
        miss = 1.0 - noisy[m].mean()
        expect = float(camera_miss_probability(table, int(w), s[None].repeat(E, 0)[m]).mean())
        sigma = math.sqrt(max(expect * (1 - expect), 1e-4) / n)
        assert abs(miss - expect) < 5 * sigma + 1e-3, (lo, hi, miss, expect)
        rates.append(miss)
    assert all(b >= a - 0.01 for a, b in zip(rates, rates[1:]))  # grows with distance
    if w == Weather.NIGHT:
        # nothing is missed inside the headlight range
        near = (clean == 1) & (s[None] < CFG.weather.night.headlight_range)
        assert noisy[near].all() and rates[-1] > 0.5
    if w == Weather.FOG:
        assert rates[0] < 0.4 and rates[-1] > 0.9
    if w == Weather.RAIN:
        assert rates[-1] < 0.3  # mild


def test_fog_visibility_parameter_changes_the_range():
    far = SensorConfig(weather=WeatherConfig(fog=FogConfig(visibility=200.0)))
    t_far = weather_table(far.weather)
    t_near = weather_table(CFG.weather)
    s = np.array([10.0])
    assert camera_miss_probability(t_far, Weather.FOG, s)[0] < 0.15
    assert camera_miss_probability(t_near, Weather.FOG, s)[0] == pytest.approx(
        1 - math.exp(-3 * 10 / 20)
    )


def test_rain_degrades_the_lidar_and_bev(rig, scene):
    _, bev_c, r_c = _obs(rig, scene, Weather.SUNNY)
    _, bev_r, r_r = _obs(rig, scene, Weather.RAIN)
    rain = CFG.weather.rain
    assert (bev_r <= bev_c).all() and bev_r.sum() < 0.95 * bev_c.sum()
    changed = r_r != r_c
    # dropouts report the maximum range; spurious returns lie in the documented band
    dropped = changed & (r_r == 15.0)
    spurious = changed & (r_r < r_c)
    assert (changed == (dropped | spurious)).all()
    assert (r_r[spurious] >= rain.spurious_min).all()
    assert (r_r[spurious] <= rain.spurious_max).all()
    hit = r_c < 15.0
    drop_rate = dropped[hit].mean()
    n = hit.sum()
    assert abs(drop_rate - rain.lidar_dropout) < 5 * math.sqrt(0.09 / n) + 0.005
    spur_rate = spurious.sum() / r_c.size
    expect = (1 - rain.lidar_dropout) * rain.spurious * (r_c > rain.spurious_min).mean()
    assert abs(spur_rate - expect) < 0.3 * expect
