"""Small synthetic lane graphs and a tiny driver for the traffic tests."""

from __future__ import annotations

import numpy as np

from drlth.sim.traffic import LaneGraph, TrafficState, step_traffic

DT = 0.05  # physics sub-step [s]


def straight(length: float = 300.0, width: float = 4.0, y: float = 0.0) -> LaneGraph:
    """One eastbound lane along y = const, no successor (a dead end at x = length)."""
    xs = np.linspace(0.0, length, int(length) + 1)
    return LaneGraph.from_polylines([np.c_[xs, np.full_like(xs, y)]], width, [[]])


def arc_points(cx, cy, radius, a0, a1, step=0.5):
    """Points of a counter-clockwise arc from angle a0 to a1 [rad]."""
    n = max(int(abs(a1 - a0) * radius / step), 2) + 1
    a = np.linspace(a0, a1, n)
    return np.c_[cx + radius * np.cos(a), cy + radius * np.sin(a)]


def loop(radius: float = 40.0, width: float = 4.0) -> LaneGraph:
    """A closed circular lane (its own successor), counter-clockwise around the origin."""
    pts = arc_points(0.0, 0.0, radius, 0.0, 2 * np.pi, step=0.8)
    pts[-1] = pts[0]
    return LaneGraph.from_polylines([pts], width, [[0]])


def fork(n_branches: int = 3, approach: float = 30.0) -> LaneGraph:
    """Lane 0 eastbound to (approach, 0), then branches 1..n: straight, left and right turns."""
    xs = np.linspace(0.0, approach, int(approach) + 1)
    lanes = [np.c_[xs, np.zeros_like(xs)]]
    a = np.linspace(np.pi / 2, 0.0, 40)  # right turn: clockwise around (approach, -12)
    branches = [
        np.c_[np.linspace(approach, approach + 30, 31), np.zeros(31)],
        arc_points(approach, 12.0, 12.0, -np.pi / 2, 0.0),  # left turn, radius 12 m
        np.c_[approach + 12.0 * np.cos(a), -12.0 + 12.0 * np.sin(a)],
    ]
    lanes += branches[:n_branches]
    succ = [list(range(1, n_branches + 1))] + [[] for _ in range(n_branches)]
    return LaneGraph.from_polylines(lanes, 4.0, succ, [False] + [True] * n_branches)


def one_vehicle_state(n_env=1, n_veh=1, n_cyc=0, length=4.5, width=1.9, vdes=8.0):
    """A state with ``n_veh`` active vehicles per env, at the origin of lane 0, at rest."""
    st = TrafficState.empty(n_env, n_veh, n_cyc)
    st.veh_active[:] = True
    st.veh_length[:] = length
    st.veh_width[:] = width
    st.veh_vdes[:] = vdes
    return st


def place_vehicle(graph, st, e, i, lane, s, speed=0.0):
    """Put vehicle i of env e on (lane, s), aligned with the lane."""
    x, y, yaw, _ = graph.pose(lane, s)
    st.veh_lane[e, i] = lane
    st.veh_s[e, i] = s
    st.veh_pos[e, i] = (x, y)
    st.veh_yaw[e, i] = yaw
    st.veh_speed[e, i] = speed


def run(graph, st, steps, record=None, **kw):
    """Step ``steps`` times; ``record(st)`` is called after each step and its results listed."""
    out = []
    for _ in range(steps):
        step_traffic(graph, st, DT, **kw)
        if record is not None:
            out.append(record(st))
    return out
