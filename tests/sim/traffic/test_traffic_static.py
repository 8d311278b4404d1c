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


def _reference_candidate(graph, surface, allowed, origin, res, p, lane, s, parked, placed, kc):
    """The numpy checks of one draw as place_static_obstacles made them before
    they moved into the Numba helper ``_static_candidate`` (the oracle)."""
    from drlth.sim.traffic.static import _box_cells_ok

    hl, hw = (0.5 * p.parked_length, 0.5 * p.parked_width) if parked else (
        0.5 * p.barrier_length, 0.5 * p.barrier_width)  # fmt: skip
    x, y, yaw, lw = graph.pose(lane, s)
    nx, ny = -math.sin(yaw), math.cos(yaw)
    edge = 0.5 * lw + 0.5
    col = int(math.floor((x - edge * nx - origin[0]) / res))
    row = int(math.floor((y - edge * ny - origin[1]) / res))
    if 0 <= row < surface.shape[0] and 0 <= col < surface.shape[1]:
        if surface[row, col] in (DRIVING, JUNCTION):
            return None
    off = p.lane_clearance + hw if parked else 0.5 * lw + hw - p.barrier_intrusion
    box = np.array([x - off * nx, y - off * ny, yaw, hl, hw])
    if not _box_cells_ok(box, allowed, origin, res):
        return None
    if any(boxes_overlap(box, q, 0.5 * p.spacing) for q in placed):
        return None
    if kc.shape[0]:
        ca, sa = math.cos(yaw), math.sin(yaw)
        dx, dy = kc[:, 0] - box[0], kc[:, 1] - box[1]
        lx = np.clip(ca * dx + sa * dy, -hl, hl)
        ly = np.clip(-sa * dx + ca * dy, -hw, hw)
        qx = box[0] + ca * lx - sa * ly
        qy = box[1] + sa * lx + ca * ly
        if np.any(np.hypot(kc[:, 0] - qx, kc[:, 1] - qy) <= kc[:, 2]):
            return None
    return box


def test_static_candidate_kernel_matches_the_numpy_checks():
    from drlth.maps import load_town
    from drlth.sim.traffic.static import StaticRaster, StaticRule, _static_candidate, _town_tables

    town = load_town("Town02")
    surface = np.asarray(town.surface)
    graph, allowed, _ = _town_tables(town, surface)
    origin = np.asarray(town.origin, np.float64)
    res = float(town.resolution)
    raster = StaticRaster(surface, allowed, float(origin[0]), float(origin[1]), res)
    p = StaticParams()
    rng = np.random.default_rng(5)
    placed = np.zeros((40, 5))
    n_placed = 0
    hits = 0
    for _ in range(3000):
        lane = int(rng.integers(graph.n_lanes))
        s = float(rng.uniform(-1.0, float(graph.lane_length[lane]) + 1.0))
        parked = bool(rng.random() < 0.6)
        nk = int(rng.integers(0, 6))
        kc = np.c_[rng.uniform(-100, 200, (nk, 2)), rng.uniform(0, 20, nk)].reshape(-1, 3)
        want = _reference_candidate(
            graph, surface, allowed, origin, res, p, lane, s, parked, placed[:n_placed], kc
        )
        hl, hw = (0.5 * p.parked_length, 0.5 * p.parked_width) if parked else (
            0.5 * p.barrier_length, 0.5 * p.barrier_width)  # fmt: skip
        rule = StaticRule(parked, hl, hw, p.lane_clearance, p.barrier_intrusion, 0.5 * p.spacing)
        ok, cx, cy, yaw = _static_candidate(
            lane, s, rule, graph.arrays(), raster, placed, n_placed, kc
        )
        assert ok == (want is not None)
        if ok:
            hits += 1
            assert (cx, cy, yaw) == (want[0], want[1], want[2])  # bit for bit
            if n_placed < placed.shape[0]:
                placed[n_placed] = want
                n_placed += 1
    assert hits > 50  # both outcomes exercised


def test_boxes_overlap_kernel_matches_boxes_overlap():
    from drlth.sim.traffic.static import Box, _boxes_overlap_kernel

    rng = np.random.default_rng(2)
    both = [0, 0]
    for _ in range(4000):
        a = np.r_[rng.uniform(-5, 5, 2), rng.uniform(-4, 4), rng.uniform(0.1, 3, 2)]
        b = np.r_[rng.uniform(-5, 5, 2), rng.uniform(-4, 4), rng.uniform(0.1, 3, 2)]
        inflate = float(rng.uniform(0, 0.5))
        want = boxes_overlap(a, b, inflate)
        assert _boxes_overlap_kernel(Box(*a), Box(*b), inflate) == want
        both[int(want)] += 1
    assert min(both) > 100


def _reference_spawn(graph, rng, n, half_length, min_gap, vrange, offset_fn, keep_clear):
    # spawn._spawn before its per-draw checks moved into Numba (the oracle)
    from drlth.sim.rng import WeightedDraw

    lanes = np.flatnonzero((graph.lane_length >= 2.0 * half_length + 0.5) & ~graph.lane_in_junction)
    kc = np.asarray(list(keep_clear), dtype=np.float64).reshape(-1, 3)
    weights = graph.lane_length[lanes].astype(np.float64)
    weights /= weights.sum()
    draw_lane = WeightedDraw(weights)
    out = []
    for _k in range(n):
        for _ in range(200):
            lane = int(lanes[draw_lane(rng)])
            length = float(graph.lane_length[lane])
            s = float(rng.uniform(half_length, length - half_length))
            x, y, yaw, w = graph.pose(lane, s)
            d = offset_fn(w)
            x -= d * math.sin(yaw)
            y += d * math.cos(yaw)
            if kc.shape[0] and np.any(
                np.hypot(kc[:, 0] - x, kc[:, 1] - y) < kc[:, 2] + half_length
            ):
                continue
            ok = True
            for _lane, _s, xj, yj, yawj, _d in out:
                dist = math.hypot(xj - x, yj - y)
                aligned = math.cos(yawj - yaw) > 0.5
                if dist < 2.0 * half_length + 0.5 or (
                    aligned and dist < min_gap + 2.0 * half_length
                ):
                    ok = False
                    break
            if ok:
                break
        else:
            raise SpawnError("full")
        out.append((lane, s, x, y, yaw, d))
    vdes = rng.uniform(vrange[0], vrange[1], n).astype(np.float32)
    return out, vdes


@pytest.mark.parametrize("kind", ["vehicle", "cyclist"])
def test_spawn_matches_the_python_loop_bit_for_bit(kind):
    from drlth.maps import load_town
    from drlth.sim.traffic import CyclistParams, VehicleParams, cyclist_offset, spawn_cyclists

    graph = LaneGraph.from_town(load_town("Town03"))
    for seed in range(12):
        rng = np.random.default_rng(seed)
        kc = [tuple(v) for v in np.c_[rng.uniform(-150, 150, (6, 2)), rng.uniform(1, 30, 6)]]
        n, gap = int(rng.integers(1, 25)), float(rng.uniform(2, 12))
        r1, r2 = np.random.default_rng(seed + 100), np.random.default_rng(seed + 100)
        if kind == "vehicle":
            p = VehicleParams()
            got = spawn_vehicles(graph, r1, n, min_gap=gap, keep_clear=kc)
            want, vdes = _reference_spawn(
                graph, r2, n, 0.5 * p.length, gap, (p.vdes_min, p.vdes_max), lambda w: 0.0, kc
            )
        else:
            p = CyclistParams()
            got = spawn_cyclists(graph, r1, n, min_gap=gap, keep_clear=np.array(kc))
            want, vdes = _reference_spawn(
                graph, r2, n, p.radius, gap, (p.speed_min, p.speed_max),
                lambda w, p=p: cyclist_offset(w, p), kc,
            )  # fmt: skip
        lane, s, x, y, yaw, d = (np.array(c) for c in zip(*want))
        assert np.array_equal(got.lane, lane) and np.array_equal(got.s, s.astype(np.float32))
        assert np.array_equal(got.pos, np.c_[x, y].astype(np.float32))
        assert np.array_equal(got.yaw, yaw.astype(np.float32))
        assert np.array_equal(got.d, d.astype(np.float32)) and np.array_equal(got.vdes, vdes)
        assert r1.bit_generator.state == r2.bit_generator.state


def test_gap_check_is_exact_or_undecided():
    from drlth.sim.traffic.spawn import PlacedAgents, _gap_check

    rng = np.random.default_rng(9)
    near, far = 5.0, 14.5
    undecided = 0
    for _ in range(3000):
        n = int(rng.integers(1, 6))
        x, y, yaw = (float(v) for v in rng.uniform(-50, 50, 3))
        ang = rng.uniform(-np.pi, np.pi, n)
        # distances at, just around and away from both thresholds
        dist = rng.choice(
            [near, far, np.nextafter(near, 0), np.nextafter(far, 99), 3.0, 9.0, 20.0], n
        )
        xs, ys = x + dist * np.cos(ang), y + dist * np.sin(ang)
        yaws = rng.uniform(-4, 4, n)
        want = 0
        for j in range(n):
            dj = math.hypot(xs[j] - x, ys[j] - y)
            if dj < near or (math.cos(yaws[j] - yaw) > 0.5 and dj < far):
                want = 1
                break
        got = _gap_check(x, y, yaw, PlacedAgents(xs, ys, yaws), n, near, far)
        assert got == want or got == 2
        undecided += got == 2
    assert 0 < undecided < 1500
