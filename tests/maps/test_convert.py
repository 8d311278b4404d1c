"""Conversion of the small synthetic map (conftest.py) against hand-worked values."""

from __future__ import annotations

import numpy as np
import pytest
from maps_testdata import ARC_END

from drlth.maps import ConvertConfig, Surface, convert_file


@pytest.fixture()
def synth(synth_xodr):
    return convert_file(synth_xodr, "synth", ConvertConfig(resolution=0.1))


def _lane(town, road, lane_id, section=0):
    for k in range(town.num_lanes):
        if (town.lane_road[k], town.lane_id[k], town.lane_section[k]) == (road, lane_id, section):
            return k
    raise AssertionError(f"lane {(road, lane_id, section)} missing")


def test_lane_set_and_directions(synth):
    town, meta = synth
    # road 1: 2 sections x 2 driving lanes; road 2: 2; road 3: 2
    assert town.num_lanes == 8
    k = _lane(town, 1, -1, 0)  # right lane travels with s: +x, centre at y = -1.75
    pts = town.lane_points(k)
    np.testing.assert_allclose(pts[0], [0.0, -1.75], atol=1e-5)
    np.testing.assert_allclose(pts[-1], [10.0, -1.75], atol=1e-5)
    np.testing.assert_allclose(town.lane_yaw[town.lane_slice(k)], 0.0, atol=1e-6)
    k = _lane(town, 1, 1, 1)  # left lane of section 1 travels against s: from x=20 to x=10
    pts = town.lane_points(k)
    np.testing.assert_allclose(pts[[0, -1]], [[20.0, 1.75], [10.0, 1.75]], atol=1e-5)
    np.testing.assert_allclose(np.abs(town.lane_yaw[town.lane_slice(k)]), np.pi, atol=1e-6)
    assert town.lane_length[k] == pytest.approx(10.0, abs=1e-4)


def test_arc_lane_centre_closed_form(synth):
    town, _ = synth
    # Road 2: centre of curvature (20, 20), radius 20; lane -1 centre at radius 21.75,
    # lane 1 at radius 18.25; arc angle 1 rad.
    for lid, radius in ((-1, 21.75), (1, 18.25)):
        k = _lane(town, 2, lid)
        pts = town.lane_points(k).astype(np.float64)
        np.testing.assert_allclose(np.hypot(pts[:, 0] - 20.0, pts[:, 1] - 20.0), radius, atol=1e-4)
        assert town.lane_length[k] == pytest.approx(radius * 1.0, abs=1e-3)
        s = town.lane_s[town.lane_slice(k)]
        assert np.all(np.diff(s) > 0) and np.diff(s).max() <= 0.5 + 1e-6
        # tangent of a circle about (20, 20): right lane turns left (ccw), yaw = angle + pi/2
        ang = np.arctan2(pts[:, 1] - 20.0, pts[:, 0] - 20.0)
        expect = ang + (np.pi / 2 if lid < 0 else -np.pi / 2)
        err = np.angle(np.exp(1j * (town.lane_yaw[town.lane_slice(k)] - expect)))
        np.testing.assert_allclose(err, 0.0, atol=1e-4)


def test_successors(synth):
    town, _ = synth
    succ = {k: set(town.successors(k).tolist()) for k in range(town.num_lanes)}
    r1a, r1b = _lane(town, 1, -1, 0), _lane(town, 1, -1, 1)
    r2, r3 = _lane(town, 2, -1), _lane(town, 3, -1)
    l1a, l1b, l2, l3 = (
        _lane(town, 1, 1, 0),
        _lane(town, 1, 1, 1),
        _lane(town, 2, 1),
        _lane(town, 3, 1),
    )
    assert succ[r1a] == {r1b}  # lane-section transition
    assert succ[r1b] == {r2}  # road link
    assert succ[r2] == {r3}  # junction connection laneLink
    assert succ[r3] == set()  # dead end
    assert succ[l2] == {l1b} and succ[l1b] == {l1a} and succ[l1a] == set()
    assert succ[l3] == {l2}  # leaving the junction through the connecting road's link
    assert town.lane_in_junction[r3] and not town.lane_in_junction[r2]
    ends = town.lane_xy[town.lane_offsets[1:] - 1]
    starts = town.lane_xy[town.lane_offsets[:-1]]
    for a in range(town.num_lanes):
        for b in town.successors(a):
            assert np.hypot(*(ends[a] - starts[b])) < 1e-3


def test_surface_codes_and_areas(synth):
    town, _ = synth
    at = lambda x, y: int(town.surface_at(np.array([x, y])))
    assert at(5.0, -1.0) == Surface.DRIVING and at(5.0, 3.0) == Surface.DRIVING
    assert at(5.0, -3.75) == Surface.SHOULDER
    assert at(5.0, -5.0) == Surface.SIDEWALK and at(5.0, 4.5) == Surface.SIDEWALK
    assert at(5.0, -7.0) == Surface.VOID and at(5.0, 6.0) == Surface.VOID
    # junction road 3 starts at the arc end heading 1 rad
    mid = np.array(ARC_END) + 5.0 * np.array([np.cos(1.0), np.sin(1.0)])
    assert int(town.surface_at(mid)) == Surface.JUNCTION
    areas = town.surface_areas()
    # Strip areas are width x centre-line length (exact for straight and circular strips).
    drive = 7.0 * 20 + 3.5 * 21.75 + 3.5 * 18.25
    shoulder = 0.5 * 20 + 0.5 * 23.75
    sidewalk = 2 * 20 + 2 * 20 + 2 * 25.0 + 2 * 15.0  # outer arcs r 25 / 15 (centres)
    junction = 7.0 * 10
    # junction and road 2 overlap at no cell (junction starts where road 2 ends)
    assert areas["driving"] == pytest.approx(drive, rel=0.01)
    assert areas["shoulder"] == pytest.approx(shoulder, rel=0.03)
    assert areas["sidewalk"] == pytest.approx(sidewalk, rel=0.01)
    assert areas["junction"] == pytest.approx(junction, rel=0.02)
    assert areas["parking"] == 0.0


def test_lane_heading_raster(synth):
    town, _ = synth
    h = lambda x, y: float(town.lane_heading[tuple(town.world_to_cell(np.array([x, y])))])
    assert h(5.0, -1.0) == pytest.approx(0.0, abs=2e-3)
    assert abs(h(5.0, 1.0)) == pytest.approx(np.pi, abs=2e-3)
    assert np.isnan(h(5.0, -5.0))  # sidewalk
    mid = np.array(ARC_END) + 5.0 * np.array([np.cos(1.0), np.sin(1.0)])
    assert np.isnan(h(*mid))  # junction: no single direction
    # on the arc, right lane, angle 0.5 rad around (20, 20), radius 21.75
    p = np.array([20.0, 20.0]) + 21.75 * np.array([np.sin(0.5), -np.cos(0.5)])
    assert h(*p) == pytest.approx(0.5, abs=0.03)  # a 0.5 m quad spans 0.023 rad


def test_arrays_read_only_and_dtypes(synth):
    town, _ = synth
    assert town.surface.dtype == np.uint8 and town.lane_heading.dtype == np.float16
    assert town.lane_xy.dtype == np.float32 and town.lane_offsets.dtype == np.int32
    with pytest.raises(ValueError):
        town.surface[0, 0] = 1
    assert town.drivable.sum() < town.walkable.sum()
    rc = town.world_to_cell(np.array([[town.origin[0] + 0.05, town.origin[1] + 0.25]]))
    np.testing.assert_array_equal(rc, [[2, 0]])  # row from y, col from x (0.1 m cells)


def test_carla_backend_agrees_on_synthetic(synth_xodr, synth):
    pytest.importorskip("carla")
    ours, _ = synth
    theirs, meta = convert_file(synth_xodr, "synth", ConvertConfig(resolution=0.1), "carla")
    assert meta["backend"] == "carla"
    assert theirs.num_lanes == ours.num_lanes
    assert np.abs(theirs.lane_length.sum() - ours.lane_length.sum()) < 0.05
    a, b = ours.surface_areas(), theirs.surface_areas()
    assert b["driving"] == pytest.approx(a["driving"], rel=0.02)
    assert b["junction"] == pytest.approx(a["junction"], rel=0.05)
