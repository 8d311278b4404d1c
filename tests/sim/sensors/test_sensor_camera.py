"""FPV mask: per-pixel reference, a disc 5 m ahead, buildings, the horizon."""

import math

import numpy as np
import pytest
from sensor_reference import ref_fpv
from sensor_scenes import (
    NO_BOXES,
    NO_DISCS,
    ORIGIN,
    RES,
    make_rig,
    observe_one,
    random_agents,
    random_map,
)

from drlth.sim.sensors import SensorConfig, SensorRig

CFG = SensorConfig()


def _random_scene(seed, occluders):
    rng = np.random.default_rng(seed)
    drivable, occ = random_map(rng, occluders=occluders)
    discs, boxes = random_agents(rng, nd=25, nb=6, spread=12.0)
    pose = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi))
    return drivable, occ, discs, boxes, pose


@pytest.mark.parametrize("seed", [10, 11])
def test_fpv_matches_per_pixel_reference_exactly(seed):
    drivable, occ, discs, boxes, pose = _random_scene(seed, occluders=False)
    rig = make_rig(drivable, occ)
    fpv, _, _ = observe_one(rig, pose, discs, boxes)
    ref = ref_fpv(pose, discs, boxes, drivable, occ, ORIGIN, RES, CFG)
    np.testing.assert_array_equal(fpv, ref)
    assert fpv.sum() > 300


def test_fpv_with_buildings_close_to_exact_reference():
    # the kernel tests buildings along 256 azimuth rays; the reference per pixel
    drivable, occ, discs, boxes, pose = _random_scene(12, occluders=True)
    rig = make_rig(drivable, occ)
    fpv, _, _ = observe_one(rig, pose, discs, boxes)
    ref = ref_fpv(pose, discs, boxes, drivable, occ, ORIGIN, RES, CFG)
    no_occ = ref_fpv(pose, discs, boxes, drivable, occ, ORIGIN, RES, CFG, exact_occluders=False)
    hidden = int((no_occ != ref).sum())
    assert hidden > 50  # buildings do hide ground in this scene
    assert (fpv != ref).sum() <= max(3, 0.03 * hidden)


def _clear_scene(occ=None):
    """A 100 m x 100 m drivable square around the robot (the camera sees up to 40 m)."""
    occ = np.zeros((400, 400), np.uint8) if occ is None else occ
    return SensorRig(CFG, np.ones((400, 400), bool), occ, (-50.0, -50.0), 0.25)


def _pixel_ground(v, u):
    """Horizontal distance [m] from the camera to the ground seen by pixel (v, u)."""
    f = 42.0
    p = math.radians(10.0)
    a = (u + 0.5 - 42) / f
    b = (v + 0.5 - 42) / f
    dz = -b * math.cos(p) - math.sin(p)
    if dz >= 0:
        return math.inf
    return 1.2 / -dz * math.hypot(math.cos(p) - b * math.sin(p), a)


def test_horizon_and_ground_rows():
    rig = _clear_scene()
    fpv, _, _ = observe_one(rig, (0.0, 0.0, 0.0), NO_DISCS, NO_BOXES)
    s = np.array([[_pixel_ground(v, u) for u in range(84)] for v in range(84)])
    # open drivable ground: 1 exactly where the ray meets the ground within 40 m
    np.testing.assert_array_equal(fpv, (s <= 40.0).astype(np.uint8))
    # the horizon lies tan(10 deg) * 42 = 7.4 px above the image centre
    assert fpv[:34].sum() == 0 and fpv[40:].all()


def test_disc_5m_ahead_makes_a_central_blob_and_hides_the_ground_behind():
    rig = _clear_scene()
    clean, _, _ = observe_one(rig, (0.0, 0.0, 0.0), NO_DISCS, NO_BOXES)
    # 5 m ahead of the camera (mounted 1.1 m ahead of the robot centre)
    disc = np.array([[6.1, 0.0, 0.3, 1.7]], np.float32)
    fpv, _, _ = observe_one(rig, (0.0, 0.0, 0.0), disc, NO_BOXES)
    blob = (clean == 1) & (fpv == 0)
    assert (fpv <= clean).all()  # an agent only removes ground
    rows, cols = np.nonzero(blob)
    assert len(rows) > 20
    # centred: left-right symmetric, half-width asin(0.3/5) * 42 / tan(45) ~ 2.5 px
    np.testing.assert_array_equal(blob, blob[:, ::-1])
    assert cols.min() >= 38 and cols.max() <= 45
    # the ground behind the disc is hidden up to the horizon; closer ground is kept
    for v in range(84):
        s = _pixel_ground(v, 41)
        if s > 5.0 and s <= 40:
            assert fpv[v, 41] == 0, v
        if s < 4.6:
            assert fpv[v, 41] == 1, v


def test_low_agent_does_not_hide_the_far_ground_above_it():
    # a 0.3 m high box 5 m ahead hides the ground just behind it, not far beyond
    rig = _clear_scene()
    box = np.array([[6.6, 0.0, 0.0, 0.5, 1.0, 0.3]], np.float32)
    fpv, _, _ = observe_one(rig, (0.0, 0.0, 0.0), NO_DISCS, box)
    col = 41
    s = np.array([_pixel_ground(v, col) for v in range(84)])
    assert fpv[(s > 5.0) & (s < 6.0), col].sum() == 0  # on top of the box footprint
    # the ray over the box top (height 0.3 m at 6 m) meets the ground at 6 * 1.2 / 0.9 = 8 m
    assert fpv[(s > 8.1) & (s < 40), col].all()


def test_building_blocks_the_camera():
    occ = np.zeros((400, 400), np.uint8)
    occ[190:210, 230:232] = 1  # a thin building wall x in [7.5, 8) m, |y| < 2.5 m
    rig = _clear_scene(occ)
    fpv, _, r = observe_one(rig, (0.0, 0.0, 0.0), NO_DISCS, NO_BOXES)
    assert r[0] == pytest.approx(7.5)
    s = np.array([_pixel_ground(v, 41) for v in range(84)])
    assert fpv[(s > 6.5) & (s < 40), 41].sum() == 0  # wall is 6.4 m from the camera
    assert fpv[(s < 6.3), 41].all()
    # beside the wall (far right of the image) the far ground is visible
    assert fpv[(s > 10) & (s < 40), 83].any()
