"""Static obstacles at the road side and spawn spacing of lane followers."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from traffic_graphs import loop

from drlth.errors import SpawnError
from drlth.sim.traffic import LaneGraph, boxes_overlap, place_static_obstacles, spawn_vehicles
from drlth.sim.traffic.static import DRIVING, JUNCTION, SHOULDER, SIDEWALK, StaticParams

RES = 0.25
ORIGIN = np.array([-5.0, -20.0])


@dataclass(frozen=True)
class FakeTown:
    """The TownMap fields place_static_obstacles reads."""

    surface: np.ndarray
    origin: np.ndarray
    resolution: float
    graph: LaneGraph

    def __getattr__(self, name):
        return getattr(self.graph, name)


def _paint(surface, code, x0, x1, y0, y1):
    c0, c1 = int((x0 - ORIGIN[0]) / RES), int((x1 - ORIGIN[0]) / RES)
    r0, r1 = int((y0 - ORIGIN[1]) / RES), int((y1 - ORIGIN[1]) / RES)
    surface[r0:r1, c0:c1] = code


def make_town(two_eastbound: bool = False) -> FakeTown:
    """A 120 m two-way road (4 m lanes, 0.3 m shoulders, 4 m sidewalks) into a junction.

    Lanes: 0 eastbound at y = -2 -> 2 (junction lane, x 120..140); 1 westbound at y = 2;
    with ``two_eastbound`` a second eastbound lane 3 at y = -6 (then the right-most).
    """
    surface = np.zeros((160, 640), np.uint8)  # 40 m x 160 m
    low = -8.0 if two_eastbound else -4.0
    _paint(surface, SIDEWALK, 0, 120, low - 4.3, 8.3)
    _paint(surface, SHOULDER, 0, 120, low - 0.3, 4.3)
    _paint(surface, DRIVING, 0, 120, low, 4.0)
    _paint(surface, JUNCTION, 120, 140, low, 4.0)
    xs = np.linspace(0, 120, 121)
    lanes = [np.c_[xs, np.full_like(xs, -2.0)], np.c_[xs[::-1], np.full_like(xs, 2.0)]]
    lanes.append(np.c_[np.linspace(120, 140, 21), np.full(21, -2.0)])
    succ = [[2], [], []]
    junction = [False, False, True]
    if two_eastbound:
        lanes.append(np.c_[xs, np.full_like(xs, -6.0)])
        succ.append([])
        junction.append(False)
    graph = LaneGraph.from_polylines(lanes, 4.0, succ, junction)
    return FakeTown(surface, ORIGIN, RES, graph)


def _on_cells(box, surface, allowed_codes):
    cx, cy, yaw, hl, hw = box
    u, v = np.meshgrid(np.linspace(-hl, hl, 20), np.linspace(-hw, hw, 6))
    x = cx + math.cos(yaw) * u - math.sin(yaw) * v
    y = cy + math.sin(yaw) * u + math.cos(yaw) * v
    codes = surface[((y - ORIGIN[1]) / RES).astype(int), ((x - ORIGIN[0]) / RES).astype(int)]
    return np.isin(codes, allowed_codes).all()


def _check_layout(town, boxes, n_parked):
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes_overlap(boxes[i], boxes[j], 0.2)
    for b in boxes:
        assert _on_cells(b, town.surface, (DRIVING, SHOULDER, SIDEWALK))  # never junction/void
        assert b[0] + b[3] < 120.0  # not inside the junction


def test_parked_cars_and_barriers_at_the_right_edge():
    town = make_town()
    boxes, heights = place_static_obstacles(town, np.random.default_rng(0), 5, 4)
    assert boxes.shape == (9, 5) and boxes.dtype == np.float32
    np.testing.assert_allclose(heights, [1.5] * 5 + [1.0] * 4)
    np.testing.assert_allclose(boxes[:5, 3:], [[2.25, 0.95]] * 5)
    np.testing.assert_allclose(boxes[5:, 3:], [[1.0, 0.2]] * 4)
    _check_layout(town, boxes, 5)
    for k, b in enumerate(boxes):
        east = abs(math.remainder(float(b[2]), 2 * math.pi)) < 1e-3
        assert east or abs(abs(math.remainder(float(b[2]), 2 * math.pi)) - math.pi) < 1e-3
        lane_y = -2.0 if east else 2.0
        right = -1.0 if east else 1.0  # the right side of the travel direction
        off = (b[1] - lane_y) * right  # lateral offset to the right of the lane centre
        if k < 5:
            assert off - 0.95 == pytest.approx(1.2, abs=1e-4)  # inner side 1.2 m from centre
        else:
            assert off - 0.2 == pytest.approx(2.0 - 0.2, abs=1e-4)  # 0.2 m into the lane


def test_only_the_right_most_lane_gets_obstacles():
    town = make_town(two_eastbound=True)
    boxes, _ = place_static_obstacles(town, np.random.default_rng(1), 6, 3)
    east = np.abs(np.remainder(boxes[:, 2] + np.pi, 2 * np.pi) - np.pi) < 1e-3
    assert east.any()
    assert np.all(boxes[east, 1] < -6.0)  # right of the outer eastbound lane, not of y = -2


def test_keep_clear_discs_are_respected():
    town = make_town()
    keep = [(x, y, 3.0) for x in range(0, 100, 2) for y in (-4.0, 4.0)]
    boxes, _ = place_static_obstacles(town, np.random.default_rng(2), 2, 2, keep_clear=keep)
    assert np.all(boxes[:, 0] - boxes[:, 3] > 100.0)


def test_impossible_placement_is_a_clear_bounded_error():
    town = make_town()
    t0 = time.perf_counter()
    with pytest.raises(SpawnError, match=r"parked car \d+ of 100"):
        place_static_obstacles(town, np.random.default_rng(0), 100, 0)
    with pytest.raises(SpawnError, match="barrier"):
        place_static_obstacles(
            town, np.random.default_rng(0), 0, 3, params=StaticParams(barrier_intrusion=-6.0)
        )  # would stand on void: nowhere to go
    with pytest.raises(SpawnError, match="non-negative"):
        place_static_obstacles(town, np.random.default_rng(0), -1, 0)
    assert time.perf_counter() - t0 < 10.0


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31), n_parked=st.integers(0, 8), n_barriers=st.integers(0, 6))
def test_placement_never_overlaps(seed, n_parked, n_barriers):
    town = make_town()
    try:
        boxes, heights = place_static_obstacles(
            town, np.random.default_rng(seed), n_parked, n_barriers
        )
    except SpawnError:
        return
    assert boxes.shape == (n_parked + n_barriers, 5) and heights.shape == (len(boxes),)
    _check_layout(town, boxes, n_parked)


def test_same_seed_same_layout():
    town = make_town()
    a, _ = place_static_obstacles(town, np.random.default_rng(5), 3, 3)
    b, _ = place_static_obstacles(town, np.random.default_rng(5), 3, 3)
    c, _ = place_static_obstacles(town, np.random.default_rng(6), 3, 3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_spawn_vehicles_spacing_and_errors():
    g = loop(radius=60.0)  # about 377 m of lane
    sp = spawn_vehicles(g, np.random.default_rng(0), 12, min_gap=10.0)
    s = np.sort(sp.s.astype(np.float64))
    gaps = np.diff(np.r_[s, s[0] + g.lane_length[0]]) - 4.5
    assert gaps.min() >= 10.0 - 1e-3
    np.testing.assert_allclose(np.hypot(sp.pos[:, 0], sp.pos[:, 1]), 60.0, atol=0.02)
    assert np.all((sp.vdes >= 5.0) & (sp.vdes <= 9.0))
    keep = [(60.0, 0.0, 20.0)]
    sp = spawn_vehicles(g, np.random.default_rng(1), 5, keep_clear=keep)
    assert np.all(np.hypot(sp.pos[:, 0] - 60.0, sp.pos[:, 1]) >= 20.0 + 2.25)
    with pytest.raises(SpawnError, match=r"vehicle \d+ of 40"):
        spawn_vehicles(g, np.random.default_rng(0), 40, min_gap=10.0, max_attempts=100)
