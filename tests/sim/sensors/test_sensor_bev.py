"""BEV map: per-cell reference, hand-built walls, orientation and rotation."""

import math

import numpy as np
import pytest
from sensor_reference import ref_bev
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

from drlth.sim.sensors.bev import bev_tables

S = 64
CELL = 30.0 / 64
# robot-frame forward coordinate of each row's centre and left coordinate of each column
ROW_X = (S / 2 - 0.5 - np.arange(S)) * CELL
COL_Y = (S / 2 - 0.5 - np.arange(S)) * CELL
DIST = np.hypot(ROW_X[:, None], COL_Y[None, :])


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_bev_matches_per_cell_reference(seed):
    rng = np.random.default_rng(seed)
    drivable, occ = random_map(rng)
    rig = make_rig(drivable, occ)
    discs, boxes = random_agents(rng)
    pose = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi))
    _, bev, ranges = observe_one(rig, pose, discs, boxes)
    ref = ref_bev(pose, discs, boxes, drivable, occ, ORIGIN, RES, ranges, S, CELL)
    np.testing.assert_array_equal(bev, ref)
    assert 200 < bev.sum() < 3000  # neither empty nor trivially full


def _wall_expectations(bev):
    # rows 0..20 have centres at x >= 5.39 m: inside or behind the wall
    assert bev[:21].sum() == 0
    # rows 22.. (x <= 4.45 m) see all drivable ground within 15 m
    np.testing.assert_array_equal(bev[22:], (DIST[22:] < 15.0).astype(np.uint8))
    # row 21 (x = 4.92 m) is seen at least within 45 deg of the heading
    front = np.abs(COL_Y) < ROW_X[21]
    assert bev[21, front].all()


def test_wall_box_at_5m_lands_in_expected_rows():
    rig = make_rig(np.ones(SHAPE, bool), np.zeros(SHAPE, np.uint8))
    wall = np.array([[5.25, 0.0, 0.0, 0.25, 20.0, 2.0]], np.float32)
    _, bev, _ = observe_one(rig, (0.0, 0.0, 0.0), NO_DISCS, wall)
    _wall_expectations(bev)


def test_wall_of_occluder_cells_at_5m():
    occ = np.zeros(SHAPE, np.uint8)
    occ[:, 100:102] = 1  # x in [5.0, 5.5) m
    drivable = np.ones(SHAPE, bool)
    rig = make_rig(drivable, occ)
    _, bev, r = observe_one(rig, (0.0, 0.0, 0.0), NO_DISCS, NO_BOXES)
    assert r[0] == pytest.approx(5.0)
    _wall_expectations(bev)


def test_offroad_and_layout_left_is_column_zero():
    # only the half-plane y > 0 (the robot's left when facing +x) is drivable
    drivable = np.zeros(SHAPE, bool)
    drivable[80:, :] = True
    rig = make_rig(drivable, np.zeros(SHAPE, np.uint8))
    _, bev, _ = observe_one(rig, (0.0, 0.0, 0.0), NO_DISCS, NO_BOXES)
    np.testing.assert_array_equal(bev[:, 32:], 0)
    np.testing.assert_array_equal(bev[:, :32], (DIST[:, :32] < 15).astype(np.uint8))
    # facing -y the drivable half is behind: the bottom half of the image
    _, bev, _ = observe_one(rig, (0.0, 0.0, -math.pi / 2), NO_DISCS, NO_BOXES)
    np.testing.assert_array_equal(bev[:32], 0)
    np.testing.assert_array_equal(bev[32:], (DIST[32:] < 15).astype(np.uint8))


def test_disc_hides_the_ground_behind_it():
    rig = make_rig(np.ones(SHAPE, bool), np.zeros(SHAPE, np.uint8))
    disc = np.array([[5.0, 0.0, 1.0, 1.7]], np.float32)
    _, bev, _ = observe_one(rig, (0.0, 0.0, 0.0), disc, NO_BOXES)
    centre = slice(31, 33)  # columns with |y| = 0.23 m
    # the disc's near surface is at x = 4.0 m (4.03 m at |y| = 0.23 m)
    assert bev[23:32, centre].all()  # x in (0, 3.98]: in front of the disc
    assert bev[:23, centre].sum() == 0  # x >= 4.45: inside or behind the disc
    assert bev[10, 10] == 1  # a cell beside the shadow stays visible
    # row 10 (x = 10.08 m): the shadow (half-angle asin(1/5)) spans |y| < 2.06 m
    assert bev[10, 28:36].sum() == 0 and bev[10, 24:27].all() and bev[10, 37:40].all()


def test_turning_by_90_deg_rotates_the_bev():
    rng = np.random.default_rng(9)
    # a road cross centred on the robot: invariant under 90 deg rotations
    drivable = np.zeros(SHAPE, bool)
    drivable[64:96, :] = True
    drivable[:, 64:96] = True
    rig = make_rig(drivable, np.zeros(SHAPE, np.uint8))
    discs, boxes = random_agents(rng, spread=14.0)
    discs[np.hypot(discs[:, 0], discs[:, 1]) < 1.0, 2] = 0
    boxes[:, 3] = 0
    _, a, _ = observe_one(rig, (0.0, 0.0, 0.0), discs, boxes)
    _, b, _ = observe_one(rig, (0.0, 0.0, math.pi / 2), discs, boxes)
    # turning left by 90 deg: what was on the left (column 0) is now ahead (row 0)
    np.testing.assert_array_equal(b, np.rot90(a, k=-1))
    assert a.sum() > 300 and not np.array_equal(a, b)


def test_tables_layout():
    t = bev_tables(S, CELL, 360, 15.0)
    assert t.x[0] == pytest.approx(ROW_X[0]) and t.y[0] == pytest.approx(COL_Y[0])
    # far left column: azimuth 89.1 deg on row 31 (x = +0.23 m), 90.9 deg on row 32
    assert t.beam[31 * S + 0] == 89 and t.beam[32 * S + 0] == 91
    assert t.beam[0 * S + 32] == 0 or t.beam[0 * S + 32] == 359
