"""Cyclists: speeds 3-6 m/s, riding line near the right edge, bounded side-step, IDM stop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from traffic_graphs import DT, loop, run, straight

from drlth.errors import SpawnError
from drlth.sim.geometry import disc_box_distance
from drlth.sim.traffic import (
    CyclistParams,
    TrafficState,
    cyclist_offset,
    spawn_cyclists,
    step_traffic,
    write_env,
)

CP = CyclistParams()


def _one_cyclist(graph, s=5.0, speed=5.0, vdes=5.0):
    st = TrafficState.empty(1, 0, 1)
    st.cyc_active[0, 0] = True
    st.cyc_radius[0, 0] = CP.radius
    st.cyc_vdes[0, 0] = vdes
    st.cyc_speed[0, 0] = speed
    st.cyc_s[0, 0] = s
    st.cyc_d[0, 0] = cyclist_offset(4.0, CP)
    x, y, yaw, _ = graph.pose(0, s)
    st.cyc_pos[0, 0] = (x, y + st.cyc_d[0, 0])
    st.cyc_yaw[0, 0] = yaw
    return st


def test_riding_line_near_right_edge():
    assert cyclist_offset(4.0, CP) == pytest.approx(-(2.0 - 0.8))
    assert cyclist_offset(3.5, CP) == pytest.approx(-(1.75 - 0.8))
    assert cyclist_offset(1.0, CP) == pytest.approx(0.0, abs=0.06)  # narrow lane: centred


def test_spawned_cyclists_ride_at_3_to_6_mps():
    g = loop(radius=60.0)
    rng = np.random.default_rng(3)
    sp = spawn_cyclists(g, rng, 8, min_gap=6.0)
    assert np.all((sp.vdes >= 3.0) & (sp.vdes <= 6.0))
    assert len(set(np.round(sp.vdes, 3))) == 8  # seeded per agent
    st = TrafficState.empty(1, 0, 8)
    write_env(st, 0, seed=7, cyclists=sp, initial_speed=0.5)
    r = np.hypot(st.cyc_pos[0, :, 0], st.cyc_pos[0, :, 1])
    # counter-clockwise loop: the right edge is the outer one
    np.testing.assert_allclose(r, 60.0 + 1.2, atol=0.05)
    speeds = np.array(run(g, st, 400, record=lambda s: s.cyc_speed[0].copy()))
    assert speeds.max() <= 6.0 + 1e-4
    assert np.all(speeds <= st.cyc_vdes[0] + 1e-4)
    # the ones free ahead reach their own desired speed; nobody is slower than 3 m/s
    # unless it is closing on a slower rider
    assert np.all(speeds[-1] >= 3.0 - 0.05)


def test_side_steps_a_parked_car_within_bounds_and_returns():
    g = straight(200.0)
    st = _one_cyclist(g, s=5.0)
    d_base = float(st.cyc_d[0, 0])
    # a parked car with its inner side 1.2 m right of the lane centre
    car = np.array([[[60.0, -(1.2 + 0.95), 0.0, 2.25, 0.95, 1.5]]], np.float32)
    ds, dist = [], []

    def rec(s):
        x, y = float(s.cyc_pos[0, 0, 0]), float(s.cyc_pos[0, 0, 1])
        dist.append(disc_box_distance(x, y, CP.radius, *car[0, 0, :5]))
        ds.append(float(s.cyc_d[0, 0]))
        return x

    xs = run(g, st, 600, record=rec, boxes=car)
    ds = np.array(ds)
    assert xs[-1] > 100.0  # it got past
    assert min(dist) > 0.0  # never touched the car
    assert ds.max() - d_base > 0.3  # it did side-step (to the left)
    assert np.all(np.abs(ds - d_base) <= CP.max_shift + 1e-6)
    assert np.all(np.abs(ds) <= 2.0 - CP.radius)  # inside the lane
    assert ds[-1] == pytest.approx(d_base, abs=1e-5)  # back on its line


def test_stops_behind_a_lane_wide_obstacle():
    g = straight(200.0)
    st = _one_cyclist(g, s=5.0)
    wall = np.array([[[60.0, 0.0, 0.0, 0.5, 2.0, 1.0]]], np.float32)
    gaps = np.array(
        run(g, st, 600, record=lambda s: 59.5 - float(s.cyc_pos[0, 0, 0]) - CP.radius, boxes=wall)
    )
    assert float(st.cyc_speed[0, 0]) < 1e-3
    assert gaps[-1] == pytest.approx(CP.min_gap, abs=0.1)
    assert gaps.min() > CP.min_gap - 0.1


def test_cyclist_and_vehicle_see_each_other():
    g = straight(300.0)
    st = TrafficState.empty(1, 1, 1)
    st.veh_active[0, 0] = True
    st.veh_length[0, 0] = 4.5
    st.veh_width[0, 0] = 1.9
    st.veh_vdes[0, 0] = 10.0
    st.veh_speed[0, 0] = 10.0
    st.veh_pos[0, 0] = (5.0, 0.0)
    st.veh_s[0, 0] = 5.0
    st.cyc_active[0, 0] = True
    st.cyc_radius[0, 0] = CP.radius
    st.cyc_vdes[0, 0] = 3.0
    st.cyc_speed[0, 0] = 3.0
    st.cyc_s[0, 0] = 40.0
    st.cyc_d[0, 0] = -1.2
    st.cyc_pos[0, 0] = (40.0, -1.2)
    min_gap = math.inf
    for _ in range(800):
        step_traffic(g, st, DT)
        gap = float(st.cyc_pos[0, 0, 0]) - CP.radius - float(st.veh_pos[0, 0, 0]) - 2.25
        min_gap = min(min_gap, gap)
    assert min_gap > 4.5
    assert float(st.veh_speed[0, 0]) == pytest.approx(3.0, abs=0.05)  # it follows the rider


def test_spawn_cyclists_errors_when_they_do_not_fit():
    g = straight(30.0)
    with pytest.raises(SpawnError, match="cyclist"):
        spawn_cyclists(g, np.random.default_rng(0), 20, min_gap=4.0, max_attempts=50)
    with pytest.raises(SpawnError, match="non-negative"):
        spawn_cyclists(g, np.random.default_rng(0), -1)
