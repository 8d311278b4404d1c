"""LiDAR ranges: exact agent and occluder hits vs a per-ray reference."""

import math

import numpy as np
import pytest
from sensor_reference import ref_lidar
from sensor_scenes import (
    NO_BOXES,
    NO_DISCS,
    ORIGIN,
    RES,
    SHAPE,
    make_rig,
    observe_one,
    random_agents,
    random_map,
)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ranges_match_per_ray_reference(seed):
    rng = np.random.default_rng(seed)
    drivable, occ = random_map(rng)
    rig = make_rig(drivable, occ)
    discs, boxes = random_agents(rng)
    pose = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi))
    # keep the robot outside every agent so the scan is not trivially zero
    d = np.hypot(discs[:, 0] - pose[0], discs[:, 1] - pose[1])
    discs[d < discs[:, 2] + 0.1, 2] = 0.0
    boxes[np.hypot(boxes[:, 0] - pose[0], boxes[:, 1] - pose[1]) < 3.0, 3] = 0.0
    occ_here = occ.copy()
    _, _, ranges = observe_one(rig, pose, discs, boxes)
    ref = ref_lidar(pose, discs, boxes, occ_here, ORIGIN, RES, 360, 15.0)
    np.testing.assert_allclose(ranges, ref, atol=2e-5, rtol=0)
    assert (ranges < 15.0).sum() > 60  # the scene has plenty of returns


def test_wall_box_5m_ahead():
    rig = make_rig(np.ones(SHAPE, bool), np.zeros(SHAPE, np.uint8))
    wall = np.array([[5.25, 0.0, 0.0, 0.25, 20.0, 2.0]], np.float32)
    _, _, r = observe_one(rig, (0.0, 0.0, 0.0), NO_DISCS, wall)
    th = np.arange(360) * 2 * math.pi / 360
    expect = np.where(np.cos(th) > 0, 5.0 / np.maximum(np.cos(th), 1e-9), np.inf)
    expect = np.minimum(expect, 15.0)
    np.testing.assert_allclose(r, expect, atol=1e-5)
    assert r[0] == pytest.approx(5.0)
    assert r[90] == 15.0 and r[180] == 15.0


def test_disc_on_the_left_hits_beam_90():
    rig = make_rig(np.ones(SHAPE, bool), np.zeros(SHAPE, np.uint8))
    disc = np.array([[0.0, 4.0, 0.5, 1.7]], np.float32)
    # robot facing +x: the disc at world +y is on its left, beam 90
    _, _, r = observe_one(rig, (0.0, 0.0, 0.0), disc, NO_BOXES)
    assert r[90] == pytest.approx(3.5, abs=1e-6)
    assert r[270] == 15.0 and r[0] == 15.0
    # robot facing +y: the same disc is straight ahead
    _, _, r = observe_one(rig, (0.0, 0.0, math.pi / 2), disc, NO_BOXES)
    assert r[0] == pytest.approx(3.5, abs=1e-6)


def test_robot_inside_an_obstacle_sees_zero():
    rig = make_rig(np.ones(SHAPE, bool), np.zeros(SHAPE, np.uint8))
    disc = np.array([[0.1, 0.0, 0.5, 1.7]], np.float32)
    _, bev, r = observe_one(rig, (0.0, 0.0, 0.0), disc, NO_BOXES)
    assert (r == 0).all() and bev.sum() == 0
    box = np.array([[0.0, 0.0, 0.3, 2.0, 1.0, 1.0]], np.float32)
    _, _, r = observe_one(rig, (0.5, 0.2, 1.0), NO_DISCS, box)
    assert (r == 0).all()
    occ = np.zeros(SHAPE, np.uint8)
    occ[80, 80] = 1  # the cell holding the world origin
    rig = make_rig(np.ones(SHAPE, bool), occ)
    _, _, r = observe_one(rig, (0.1, 0.1, 0.0), NO_DISCS, NO_BOXES)
    assert (r == 0).all()
