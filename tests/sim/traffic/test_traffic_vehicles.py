"""Vehicles: bicycle kinematics, IDM speed control, lane tracking, turn choice, safety."""

from __future__ import annotations

import math

import numpy as np
import pytest
from traffic_graphs import (
    DT,
    arc_points,
    fork,
    loop,
    one_vehicle_state,
    place_vehicle,
    run,
    straight,
)

from drlth.sim.traffic import (
    CLASS_VEHICLE,
    IdmCoefs,
    LaneGraph,
    VehicleParams,
    bicycle_step,
    boxes_overlap,
    choose_successor,
    idm_accel,
    step_traffic,
)

P = VehicleParams()
IDM = IdmCoefs(3.0, 5.0, 5.0, 1.5, 4.0)  # P's accel, decel, min_gap, headway, delta


def _idm_reference(v, v0, gap, v_lead, a=3.0, b=5.0, s0=5.0, T=1.5, delta=4.0):
    s_star = s0 + max(0.0, v * T + v * (v - v_lead) / (2 * math.sqrt(a * b)))
    return a * (1 - (v / v0) ** delta - (s_star / gap) ** 2)


def test_idm_matches_formula_and_highway_env_constants():
    assert (P.accel, P.decel, P.min_gap, P.headway, P.delta) == (3.0, 5.0, 5.0, 1.5, 4.0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        v, v0, gap, vl = (
            rng.uniform(0, 12),
            rng.uniform(3, 12),
            rng.uniform(1, 60),
            rng.uniform(0, 12),
        )
        got = idm_accel(v, v0, gap, vl, IDM)
        assert got == pytest.approx(_idm_reference(v, v0, gap, vl), rel=1e-12, abs=1e-12)
    # hand-worked: v = 5, v0 = 10, gap 20, leader at rest: s* = 5 + 7.5 + 25 / (2 sqrt 15)
    s_star = 5 + 7.5 + 25 / (2 * math.sqrt(15))
    assert idm_accel(5.0, 10.0, 20.0, 0.0, IDM) == pytest.approx(
        3 * (1 - 1 / 16 - (s_star / 20) ** 2)
    )
    assert idm_accel(0.0, 8.0, 5.0, 0.0, IDM) == pytest.approx(0.0)


@pytest.mark.parametrize("steer", [0.3, -0.5])
def test_bicycle_constant_steer_is_circle_of_radius_l_over_tan(steer):
    wb, v = 2.7, 5.0
    radius = wb / math.tan(steer)  # signed: negative turns right
    x, y, yaw = 1.0, 2.0, 0.4
    cx, cy = x - radius * math.sin(yaw), y + radius * math.cos(yaw)
    for k in range(1, 300):
        x, y, yaw = bicycle_step(x, y, yaw, v, steer, wb, DT)
        psi = 0.4 + v * math.tan(steer) / wb * DT * k  # closed-form heading
        assert math.hypot(x - cx, y - cy) == pytest.approx(abs(radius), abs=1e-9)
        assert x == pytest.approx(cx + radius * math.sin(psi), abs=1e-9)
        assert y == pytest.approx(cy - radius * math.cos(psi), abs=1e-9)
    x, y, yaw = bicycle_step(0.0, 0.0, 1.0, 4.0, 0.0, wb, 0.5)
    assert (x, y, yaw) == pytest.approx((2 * math.cos(1.0), 2 * math.sin(1.0), 1.0))


def test_free_road_reaches_desired_speed():
    g = straight(600.0)
    st = one_vehicle_state(vdes=8.0)
    place_vehicle(g, st, 0, 0, 0, 5.0)
    speeds = np.array(run(g, st, 600, record=lambda s: float(s.veh_speed[0, 0])))
    assert speeds.max() <= 8.0 + 1e-4
    assert speeds[-1] == pytest.approx(8.0, abs=0.05)
    assert np.all(np.diff(speeds) >= -1e-6)  # accelerates monotonically
    assert abs(float(st.veh_pos[0, 0, 1])) < 1e-4  # stays on the centre line


@pytest.mark.parametrize("kind", ["box", "disc", "dead_end"])
def test_stops_behind_standing_obstacle_at_idm_gap(kind):
    g = straight(300.0 if kind != "dead_end" else 150.0)
    st = one_vehicle_state(vdes=9.0)
    place_vehicle(g, st, 0, 0, 0, 10.0, speed=9.0)
    boxes = np.zeros((1, 1, 6), np.float32)
    discs = np.zeros((1, 1, 4), np.float32)
    if kind == "box":
        boxes[0, 0] = (150.0, 0.5, 0.3, 1.0, 0.5, 1.0)  # a tilted box 1 m x 2 m
        far = 150.0 - (1.0 * math.cos(0.3) + 0.5 * math.sin(0.3))  # its rear extent along x
    elif kind == "disc":
        discs[0, 0] = (150.0, -0.8, 0.3, 1.7)  # a pedestrian, off-centre but in the corridor
        far = 150.0 - 0.3
    else:
        far = 150.0  # lane end without successor
    gaps = np.array(
        run(
            g,
            st,
            1000,
            record=lambda s: far - float(s.veh_pos[0, 0, 0]) - 2.25,
            boxes=boxes,
            discs=discs,
        )
    )
    assert float(st.veh_speed[0, 0]) < 1e-3
    assert gaps[-1] == pytest.approx(P.min_gap, abs=0.1)
    # IDM approaches the jam gap from above; the speed clamp at 0 leaves at most a
    # few centimetres of overshoot
    assert gaps.min() >= P.min_gap - 0.1


def test_obstacle_outside_corridor_is_ignored():
    g = straight(300.0)
    st = one_vehicle_state(vdes=8.0)
    place_vehicle(g, st, 0, 0, 0, 10.0, speed=8.0)
    # a box in the opposite lane, 4 m left, and a pedestrian on the kerb 3 m right
    boxes = np.array([[[60.0, 4.0, math.pi, 2.25, 0.95, 1.5]]], np.float32)
    discs = np.array([[[60.0, -3.0, 0.3, 1.7]]], np.float32)
    run(g, st, 200, boxes=boxes, discs=discs)
    assert float(st.veh_speed[0, 0]) == pytest.approx(8.0, abs=0.05)


def test_follows_slow_robot_without_closing_in():
    g = straight(400.0)
    st = one_vehicle_state(vdes=8.0)
    place_vehicle(g, st, 0, 0, 0, 5.0, speed=8.0)
    robot_x, robot_v = 40.0, 1.0
    gaps = []
    for _ in range(1200):
        boxes = np.array([[[robot_x, 0.0, 0.0, 1.1, 0.75, 1.0]]], np.float32)
        vel = np.array([[[robot_v, 0.0]]], np.float32)
        step_traffic(g, st, DT, boxes=boxes, box_vel=vel)
        robot_x += robot_v * DT
        gaps.append(robot_x - 1.1 - float(st.veh_pos[0, 0, 0]) - 2.25)
    gaps = np.array(gaps)
    assert gaps.min() > P.min_gap  # never below s0 while both move
    # steady following: speed of the robot at the IDM equilibrium gap s0 + vT (1 - (v/v0)^4)^-1/2
    assert float(st.veh_speed[0, 0]) == pytest.approx(robot_v, abs=0.02)
    s_eq = (P.min_gap + robot_v * P.headway) / math.sqrt(1 - (robot_v / 8.0) ** 4)
    assert gaps[-1] == pytest.approx(s_eq, abs=0.1)


def test_lateral_tracking_error_on_arc_is_small():
    radius = 25.0
    pts = arc_points(0.0, 0.0, radius, -math.pi / 2, math.pi, step=0.5)  # 3/4 of a circle
    g = LaneGraph.from_polylines([pts], 4.0, [[]])
    st = one_vehicle_state(vdes=8.0)
    place_vehicle(g, st, 0, 0, 0, 2.0, speed=8.0)
    errs, yaw_errs = [], []

    def rec(s):
        x, y = float(s.veh_pos[0, 0, 0]), float(s.veh_pos[0, 0, 1])
        errs.append(abs(math.hypot(x, y) - radius))
        tangent = math.atan2(y, x) + math.pi / 2
        yaw_errs.append(abs(math.remainder(float(s.veh_yaw[0, 0]) - tangent, 2 * math.pi)))
        return float(s.veh_s[0, 0])

    s_hist = run(g, st, 200, record=rec)
    assert s_hist[-1] > 60.0  # it really drove along the arc
    assert max(errs[20:]) < 0.15
    assert max(yaw_errs[20:]) < 0.1
    # the lane-following arc length matches the vehicle's angle on the circle
    x, y = float(st.veh_pos[0, 0, 0]), float(st.veh_pos[0, 0, 1])
    ang = (math.atan2(y, x) + math.pi / 2) % (2 * math.pi)
    assert s_hist[-1] == pytest.approx(ang * radius, abs=0.3)


def _turns(seeds, env_order=None):
    g = fork(3)
    n = len(seeds)
    st = one_vehicle_state(n_env=n, vdes=8.0)
    st.env_seed[:] = np.asarray(seeds, np.uint64)
    for e in range(n):
        place_vehicle(g, st, e, 0, 0, 20.0, speed=8.0)
    traj = run(g, st, 60, record=lambda s: s.veh_pos[:, 0].copy())
    return g, st.veh_lane[:, 0].copy(), np.array(traj)


def test_junction_choice_is_deterministic_and_covers_all_successors():
    seeds = list(range(40))
    g, lanes, traj = _turns(seeds)
    assert set(lanes.tolist()) == {1, 2, 3}
    # the choice is the counter-based hash of (seed, class, agent, lane-change count 0)
    for seed, lane in zip(seeds, lanes):
        assert lane == choose_successor(g.succ_offsets, g.succ, seed, CLASS_VEHICLE, 0, 0, 0)
    # same seeds in another batch order: identical trajectories, env by env
    perm = np.random.default_rng(1).permutation(len(seeds))
    _, lanes2, traj2 = _turns([seeds[k] for k in perm])
    np.testing.assert_array_equal(lanes2, lanes[perm])
    np.testing.assert_array_equal(traj2, traj[:, perm])
    # the vehicle really drives the turn it chose: end point near the lane it is on
    for e, lane in enumerate(lanes):
        x, y = traj[-1, e]
        s = g.lane_s[g.lane_offsets[lane] : g.lane_offsets[lane + 1]]
        assert s[-1] > 0
        pts = g.lane_xy[g.lane_offsets[lane] : g.lane_offsets[lane + 1]]
        assert np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y)) < 0.6


def test_vehicles_on_a_loop_keep_a_safe_gap():
    g = loop(radius=40.0)
    length = float(g.lane_length[0])
    st = one_vehicle_state(n_veh=3)
    st.veh_vdes[0] = [10.0, 6.0, 3.0]  # faster ones catch up with slower ones
    for i, s in enumerate([0.0, 30.0, 60.0]):
        place_vehicle(g, st, 0, i, 0, s, speed=float(st.veh_vdes[0, i]))
    min_gap = math.inf
    for _ in range(2400):  # 120 s
        step_traffic(g, st, DT)
        s = np.sort(st.veh_s[0].astype(np.float64))
        gaps = np.diff(np.r_[s, s[0] + length]) - 4.5
        min_gap = min(min_gap, gaps.min())
        b = st.vehicle_boxes()[0]
        for i in range(3):
            for j in range(i + 1, 3):
                assert not boxes_overlap(b[i, :5], b[j, :5])
    assert min_gap > 4.0  # the jam gap is 5 m net
    # in the end they platoon behind the slowest at its speed
    np.testing.assert_allclose(st.veh_speed[0], 3.0, atol=0.05)


def test_state_stays_finite_and_inactive_slots_untouched():
    g = fork(3)
    st = one_vehicle_state(n_veh=2)
    st.veh_active[0, 1] = False
    st.veh_pos[0, 1] = (123.0, 456.0)
    place_vehicle(g, st, 0, 0, 0, 0.0, speed=5.0)
    run(g, st, 400)
    assert np.all(np.isfinite(st.veh_pos[0, 0]))
    assert tuple(st.veh_pos[0, 1]) == (123.0, 456.0)
    assert float(st.veh_speed[0, 0]) < 1e-3  # every branch is a dead end: it stopped
