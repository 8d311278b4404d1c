"""The safety layer: Nav2 Collision Monitor semantics on base-frame points."""

import math

import numpy as np
import pytest
from deploy_helpers import sim_robot

from drlth.deploy.config import Zone
from drlth.deploy.safety import SafetyLayer, approach_ratio, points_in_polygon, scan_to_points

BOX = ((2.0, 1.0), (2.0, -1.0), (0.0, -1.0), (0.0, 1.0))


def layer(*zones, hold=0.5, scale=1.0):
    from dataclasses import replace

    r = sim_robot(zones=tuple(zones), stop_hold_s=hold)
    r = replace(r, limits=replace(r.limits, angular_scale=scale))
    return SafetyLayer(r)


def test_points_in_polygon_concave():
    # an L shape: the notch at (1.5, 1.5) is outside
    poly = np.array([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)], float)
    pts = np.array([(0.5, 0.5), (1.5, 0.5), (0.5, 1.5), (1.5, 1.5), (3, 0.5), (-0.1, 1)])
    assert points_in_polygon(pts, poly).tolist() == [True, True, True, False, False, False]


def test_scan_to_points_drops_no_returns_and_applies_the_extrinsic():
    class Ext:
        x, y, yaw = 0.5, 0.0, math.pi / 2

    r = np.array([1.0, 15.0, np.inf, 0.01, 2.0], np.float32)  # beams at 0, 90, 180, 270, 360 deg
    pts = scan_to_points(r, 0.0, math.pi / 2, 0.05, 15.0, Ext)
    # beam 0 (1 m ahead of the LiDAR, LiDAR turned left) -> (0.5, 1.0); beam 4 -> (0.5, 2.0)
    assert np.allclose(pts, [(0.5, 1.0), (0.5, 2.0)], atol=1e-9)


def test_stop_needs_min_points():
    s = layer(Zone("stop", "stop", BOX, min_points=3))
    s.update_points(0.0, np.array([(1.0, 0.0), (1.5, 0.2), (5.0, 0.0)]))
    assert s.filter(0.0, 1.0, 0.2).action == "none"  # 2 points inside, 3 needed
    s.update_points(0.1, np.array([(1.0, 0.0), (1.5, 0.2), (1.9, -0.5)]))
    r = s.filter(0.1, 1.0, 0.2)
    assert (r.v, r.w, r.action, r.zone) == (0.0, 0.0, "stop", "stop")


def test_slowdown_limit_and_the_most_restrictive_wins():
    slow = Zone("slow", "slowdown", BOX, min_points=1, slowdown_ratio=0.5)
    lim = Zone("lim", "limit", BOX, min_points=1, linear_limit=0.3, angular_limit=0.9)
    s = layer(slow, lim)
    s.update_points(0.0, np.array([(1.0, 0.0)]))
    r = s.filter(0.0, 2.0, 0.8)
    assert (r.v, r.w, r.zone) == (0.3, 0.8, "lim")  # 0.3 < 2.0 * 0.5
    r = s.filter(0.0, 0.5, 0.8)
    assert (r.v, r.w, r.zone) == (0.25, 0.4, "slow")  # 0.25 < 0.3


def test_approach_scales_to_keep_the_time_before_collision():
    z = Zone(
        "ap", "approach", (), min_points=2, time_before_collision=1.5, simulation_time_step=0.05
    )
    wall = np.array([(3.02, y) for y in np.linspace(-1, 1, 9)])
    fp = np.array(sim_robot().footprint)
    # front edge 1.1 m: contact after 1.92 m at 2 m/s (0.96 s), first sampled at t = 1.0 s
    assert approach_ratio(wall, fp, 2.0, 0.0, z) == pytest.approx(1.0 / 1.5)
    s = layer(z)
    s.update_points(0.0, wall)
    r = s.filter(0.0, 2.0, 0.0)
    assert r.action == "approach" and r.v == pytest.approx(2.0 / 1.5)
    # turning away on a tight arc misses the wall within the horizon
    assert approach_ratio(np.array([(3.02, 0.0), (3.02, 0.1)]), fp, 0.3, 1.0, z) == 1.0
    # no contact within 1.5 s at 1 m/s (needs 1.92 s)
    assert approach_ratio(wall, fp, 1.0, 0.0, z) == 1.0


def test_fail_closed_nonfinite_and_hold():
    s = layer(Zone("stop", "stop", BOX, min_points=1), hold=0.5)
    assert s.filter(0.0, 1.0, 0.0).action == "stale"  # no source yet: a stop, held 0.5 s
    s.update_points(0.0, np.zeros((0, 2)))
    assert s.filter(0.1, 1.0, 0.0).action == "hold"
    s.update_points(0.6, np.zeros((0, 2)))
    assert s.filter(0.6, 1.0, 0.0).action == "none"
    assert s.filter(0.95, 1.0, 0.0).action == "stale"  # older than 0.3 s
    s.update_points(1.0, np.zeros((0, 2)))
    for bad in (math.nan, math.inf):
        r = s.filter(1.0, bad, 0.0)
        assert (r.v, r.w, r.action) == (0.0, 0.0, "nonfinite")
    # zeros are held for stop_hold_s after the stop, then motion is allowed again
    s.update_points(1.2, np.zeros((0, 2)))
    r = s.filter(1.2, 1.0, 0.0)
    assert (r.v, r.action) == (0.0, "hold")
    s.update_points(1.51, np.zeros((0, 2)))
    assert s.filter(1.51, 1.0, 0.0).v == 1.0


def test_angular_scale():
    s = layer(scale=0.5)
    s.update_points(0.0, np.zeros((0, 2)))
    r = s.filter(0.0, 1.0, 0.8)
    assert (r.v, r.w) == (1.0, 0.4)


def test_polygon_test_against_half_planes_on_convex_polygons():
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = int(rng.integers(3, 9))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        poly = np.stack([np.cos(ang), np.sin(ang)], 1) * rng.uniform(0.5, 3) + rng.normal(0, 1, 2)
        pts = rng.uniform(-4, 4, (500, 2))
        # counter-clockwise convex polygon: inside = left of every edge
        e0, e1 = poly, np.roll(poly, -1, axis=0)
        cross = (e1[:, 0] - e0[:, 0])[None] * (pts[:, 1:2] - e0[:, 1][None]) - (
            e1[:, 1] - e0[:, 1]
        )[None] * (pts[:, 0:1] - e0[:, 0][None])
        ref = (cross > 0).all(axis=1)
        assert (points_in_polygon(pts, poly) == ref).all()


def test_decisions_do_not_depend_on_float_noise_of_the_clock():
    # a clock summing 0.1 s steps in floating point and one in integer nanoseconds
    # (a replayed bag) must end the stop hold on the same tick
    s_float = layer(Zone("stop", "stop", BOX, min_points=1), hold=0.5)
    s_ns = layer(Zone("stop", "stop", BOX, min_points=1), hold=0.5)
    t, results = 0.0, []
    for k in range(900):
        t_ns = round(k * 100_000_000) * 1e-9
        pts = np.array([(1.0, 0.0)]) if k == 883 else np.zeros((0, 2))  # one stop at 88.3 s
        for lay, now in ((s_float, t), (s_ns, t_ns)):
            lay.update_points(now, pts)
        results.append((s_float.filter(t, 1.0, 0.0).action, s_ns.filter(t_ns, 1.0, 0.0).action))
        t += 0.1
    assert t != 90.0  # the float clock did drift
    assert all(a == b for a, b in results)
    assert [a for a, _ in results[883:890]] == [
        "stop",
        "hold",
        "hold",
        "hold",
        "hold",
        "none",
        "none",
    ]


def test_cloud_to_points_equals_a_filter_by_filter_reference():
    from drlth.deploy.config import Extrinsic
    from drlth.deploy.safety import cloud_to_points

    rng = np.random.default_rng(3)
    pts = np.stack(
        [rng.uniform(-15, 15, 5000), rng.uniform(-15, 15, 5000), rng.uniform(-1, 3, 5000)], 1
    ).astype(np.float32)
    pts[::97, 1] = np.nan
    pts[::89, 0] = np.inf
    pts[::83, 2] = -np.inf
    pts[:50, :2] = rng.uniform(-0.3, 0.3, (50, 2))  # inside min_range
    for ext in (None, Extrinsic(x=0.4, y=-0.2, z=0.8, yaw=0.3)):
        p = pts.astype(np.float64)
        p = p[np.isfinite(p).all(axis=1)]
        p = p[np.hypot(p[:, 0], p[:, 1]) >= 0.5]
        z = p[:, 2] + (ext.z if ext else 0.0)
        p = p[(z >= 0.05) & (z <= 2.0)]
        if ext is not None:
            c, s = math.cos(ext.yaw), math.sin(ext.yaw)
            p = np.stack([ext.x + c * p[:, 0] - s * p[:, 1], ext.y + s * p[:, 0] + c * p[:, 1]], 1)
        out = cloud_to_points(pts, ext, 0.5, 0.05, 2.0)
        assert out.shape == (len(p), 2) and len(p) > 1000
        np.testing.assert_allclose(out, p[:, :2], rtol=0, atol=1e-12)
