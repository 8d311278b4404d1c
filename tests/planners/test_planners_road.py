"""Road awareness and obstacle decoding of the planners, on hand-made BEV maps and agents."""

import math

import numpy as np
import pytest

from drlth.planners import make_planner
from drlth.planners.base import (
    BEV_SPAN_M,
    bev_cell_centres,
    known_offroad,
    moving_discs,
    offroad_points,
)
from drlth.planners.dwa import Footprint, RoadCheck, footprint_perimeter, rollout_checks

S = 64
CELL = BEV_SPAN_M / S


def _road_bev(left_edge_m: float | None = None, right_edge_m: float | None = None):
    """BEV of a straight road along the robot's x axis between two lateral edges."""
    _, y = bev_cell_centres(S)
    road = np.ones((S, S), np.uint8)
    if left_edge_m is not None:
        road[y > left_edge_m] = 0
    if right_edge_m is not None:
        road[y < -right_edge_m] = 0
    return road


def test_bev_cell_centres_layout():
    x, y = bev_cell_centres(S)
    # row 0 is farthest ahead, column 0 the far left; the robot sits at the centre corner
    assert x[0, 0] == pytest.approx((S / 2 - 0.5) * CELL)
    assert y[0, 0] == pytest.approx((S / 2 - 0.5) * CELL)
    assert x[31, 0] == pytest.approx(0.5 * CELL) and x[32, 0] == pytest.approx(-0.5 * CELL)
    assert y[0, 32] == pytest.approx(-0.5 * CELL)


def test_known_offroad_needs_sight_and_drops_isolated_cells():
    bev = _road_bev(left_edge_m=3.0)
    ranges = np.full(360, 15.0, np.float32)
    off = known_offroad(bev, ranges)
    x, y = bev_cell_centres(S)
    # seen (closer than 15 m - half a cell) and not drivable
    expect = (y > 3.0) & (np.hypot(x, y) < 15.0 - 0.5 * CELL)
    assert np.array_equal(off, expect)
    # a wall 4 m ahead in every direction hides everything beyond it
    off4 = known_offroad(bev, np.full(360, 4.0, np.float32))
    assert off4.sum() > 0 and np.all(np.hypot(x, y)[off4] < 4.0)
    # a single 0 cell in open road is label noise, not a kerb
    noisy = np.ones((S, S), np.uint8)
    noisy[10, 10] = 0
    assert not known_offroad(noisy, ranges).any()
    assert known_offroad(noisy, ranges, min_neighbours=0)[10, 10]
    # history stacks use their newest frame
    stack = np.stack([np.ones((S, S), np.uint8), bev])
    assert np.array_equal(known_offroad(stack, ranges), off)
    pts = offroad_points(off)
    assert pts.shape == (int(off.sum()), 2) and np.all(pts[:, 1] > 3.0)


def test_moving_discs_expands_vehicles_and_drops_statics():
    agents = np.zeros((32, 7), np.float32)
    r = 2.5
    agents[0] = [10.0, 2.0, 0.0, 3.0, r, 3, 1]  # vehicle driving along +y
    agents[1] = [5.0, -1.0, 0.0, 0.0, 2.0, 4, 1]  # static box: LiDAR only
    agents[2] = [6.0, 0.0, 0.0, 0.05, 2.4, 3, 1]  # stopped vehicle: LiDAR only
    agents[3] = [3.0, 1.0, -1.0, 0.0, 0.3, 1, 1]  # pedestrian
    agents[4] = [9.0, 9.0, 1.0, 1.0, 0.3, 1, 0]  # invalid row
    d = moving_discs(agents)
    assert d.shape == (5, 6)
    veh = d[d[:, 5] == 3]
    a = math.atan(1 / 2.4)
    hl, hw = r * math.cos(a), r * math.sin(a)
    # discs on the velocity line x = 10, centred on the vehicle, spanning hl - hw each way
    assert np.allclose(veh[:, 0], 10.0)
    assert veh[:, 1].min() == pytest.approx(2.0 - (hl - hw))
    assert veh[:, 1].max() == pytest.approx(2.0 + (hl - hw))
    assert np.allclose(veh[:, 4], 1.1 * hw) and np.allclose(veh[:, 3], 3.0)
    assert np.allclose(d[d[:, 5] == 1][0, :5], [3.0, 1.0, -1.0, 0.0, 0.3], atol=1e-6)


def test_rollout_checks_clearance_and_road_exit():
    times = np.arange(1, 11) * 0.2
    vs = np.array([1.0, 1.0, 0.0])
    ws = np.array([0.0, 0.5, 0.0])
    fp = footprint_perimeter(0.0)
    # one LiDAR point 5 m ahead: straight at 1 m/s ends (t = 2 s) with the nose 3.1 m
    # from the origin -> 1.9 m clearance; standing still keeps 5 - 1.1 = 3.9 m
    pts = np.array([[5.0, 0.0]])
    body = Footprint(fp, 1.1, 0.75)
    no_road = RoadCheck(np.zeros((0, 0), bool), CELL)
    clear, ped, off_k = rollout_checks(vs, ws, times, pts, np.zeros((0, 6)), body, no_road, 2.0)
    assert clear[0] == pytest.approx(1.9)
    assert clear[2] == pytest.approx(3.9)
    assert np.all(np.isinf(ped)) and np.all(off_k == 10)
    # a pedestrian walking toward the robot at 1 m/s from 6 m: the stopped robot's
    # clearance is 6 - 2 - 1.1 - 0.3 = 2.6 m at 2 s, 6 - 0.5 - 1.4 = 4.1 m with a 0.5 s horizon
    disc = np.array([[6.0, 0.0, -1.0, 0.0, 0.3, 1.0]])
    c2, p2, _ = rollout_checks(vs[2:], ws[2:], times, np.zeros((0, 2)), disc, body, no_road, 2.0)
    assert c2[0] == pytest.approx(2.6) and p2[0] == pytest.approx(2.6)
    c3, _, _ = rollout_checks(vs[2:], ws[2:], times, np.zeros((0, 2)), disc, body, no_road, 0.5)
    assert c3[0] == pytest.approx(4.1)
    # road edge 1.5 m to the left: turning left leaves the road, straight on does not
    off = known_offroad(_road_bev(left_edge_m=1.5), np.full(360, 15.0, np.float32))
    road = RoadCheck(off, CELL)
    _, _, k = rollout_checks(vs, ws, times, np.zeros((0, 2)), np.zeros((0, 6)), body, road, 2.0)
    assert k[0] == 10 and k[2] == 10
    assert k[1] < 10


def _obs(goal_bearing: float, bev=None):
    obs = {
        "goal": np.array([10.0, math.cos(goal_bearing), math.sin(goal_bearing)], np.float32),
        "velocity": np.array([1.0, 0.0], np.float32),
        "ranges": np.full(360, 15.0, np.float32),
        "agents": np.zeros((32, 7), np.float32),
    }
    if bev is not None:
        obs["bev"] = bev
    return obs


@pytest.mark.parametrize("name", ["dwa", "orca"])
def test_planners_do_not_cut_across_the_kerb(name):
    # subgoal 60 deg to the left, kerb 1.3 m to the left (0.55 m beside the footprint)
    p = make_planner(name)
    p.reset(0)
    bearing = math.radians(60)
    blind = p.act(_obs(bearing))
    seen = p.act(_obs(bearing, _road_bev(left_edge_m=1.3)))
    assert blind[1] > 0.2  # without the map it turns toward the subgoal
    # with the kerb in view it keeps the footprint on the road over 1 s
    times = np.arange(1, 11) * 0.1
    off = known_offroad(_road_bev(left_edge_m=1.3), np.full(360, 15.0, np.float32))
    _, _, k = rollout_checks(
        np.array([float(seen[0])]),
        np.array([float(seen[1])]),
        times,
        np.zeros((0, 2)),
        np.zeros((0, 6)),
        Footprint(footprint_perimeter(0.0), 1.1, 0.75),
        RoadCheck(off, CELL),
        1.0,
    )
    assert k[0] == 10


def test_dwa_slows_down_next_to_pedestrians():
    p = make_planner("dwa")
    p.reset(0)
    obs = _obs(0.0)
    # at 1.6 m/s the window reaches 1.9 m/s, and the braking sample 1.6 - 3.0 * 0.2 = 1.0
    obs["velocity"] = np.array([1.6, 0.0], np.float32)
    free = p.act(obs)
    obs["agents"][0] = [0.0, 1.45, 0.0, 0.0, 0.3, 1, 1]  # standing 0.4 m beside the footprint
    near = p.act(obs)
    cap = 1.0 + (2.0 - 1.0) * 0.4 / 2.0  # ped_slow_v + (v_max - ped_slow_v) d / ped_slow_dist
    assert free[0] == pytest.approx(1.9)
    assert near[0] <= cap + 1e-6
