"""The packaged towns: loading, areas, lane directions, point spacing."""

from __future__ import annotations

import numpy as np
import pytest
from maps_testdata import xodr_source

from drlth.errors import MapError
from drlth.maps import PACKAGED_TOWNS, Surface, load_town
from drlth.maps.convert import _lane_frames, _section_samples
from drlth.maps.opendrive import read_opendrive


@pytest.mark.parametrize("name", PACKAGED_TOWNS)
def test_town_loads_read_only_and_sane(name):
    town = load_town(name)
    assert load_town(name) is town  # cached
    assert town.resolution <= 0.25
    for field in ("surface", "lane_heading", "lane_xy", "succ"):
        assert not getattr(town, field).flags.writeable
    areas = town.surface_areas()
    # every town has kilometres of road, some sidewalk (Town07 is rural) and junctions
    assert areas["driving"] > 5000 and areas["sidewalk"] > 1000 and areas["junction"] > 1000
    assert town.num_lanes > 50 and town.lane_in_junction.any()
    # lane points: ordered, spaced <= 1 m (0.5 m target), s consistent with the polyline
    d = np.hypot(*np.diff(town.lane_xy.astype(np.float64), axis=0).T)
    same_lane = np.ones(len(d), bool)
    same_lane[town.lane_offsets[1:-1] - 1] = False
    assert d[same_lane].max() <= 1.0
    ds = np.diff(town.lane_s)[same_lane]
    np.testing.assert_allclose(ds, d[same_lane], atol=2e-3)
    ends = town.lane_offsets[1:] - 1
    np.testing.assert_allclose(town.lane_s[ends], town.lane_length, atol=1e-3)
    # successors start where their predecessor ends
    starts = town.lane_xy[town.lane_offsets[:-1]]
    for k in range(town.num_lanes):
        for j in town.successors(k):
            assert np.hypot(*(town.lane_xy[ends[k]] - starts[j])) < 1.0


def _strip_area(road, sec, lane_types, junction: bool) -> float:
    if road.in_junction != junction:
        return 0.0
    s = _section_samples(road, sec, 0.5)
    total = 0.0
    for lane, _, w, p_in, p_out in _lane_frames(road, sec, s):
        if lane.type in lane_types:
            c = 0.5 * (p_in + p_out)
            total += float(np.sum(0.5 * (w[1:] + w[:-1]) * np.hypot(*np.diff(c, axis=0).T)))
    return total


@pytest.mark.parametrize("name", PACKAGED_TOWNS)
def test_driving_area_matches_lane_length_times_width(name):
    town = load_town(name)
    # from the lane graph: sum of width x ds over the non-junction lanes
    area = 0.0
    for k in np.flatnonzero(~town.lane_in_junction):
        sl = town.lane_slice(k)
        w, s = town.lane_width[sl].astype(np.float64), town.lane_s[sl].astype(np.float64)
        area += float(np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(s)))
    # plus bidirectional lanes (DRIVING cells but not graph lanes), from the source file
    od, _ = read_opendrive(xodr_source(name))
    area += sum(
        _strip_area(r, sec, {"bidirectional"}, False)
        for r in od.roads.values()
        for sec in r.sections
    )
    # Cells at a junction's edge may go to JUNCTION; 1.5% covers that and the pixelation.
    assert town.surface_areas()["driving"] == pytest.approx(area, rel=0.015)


@pytest.mark.parametrize("name", PACKAGED_TOWNS)
def test_lane_heading_agrees_with_nearest_lane_point(name):
    town = load_town(name)
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(town.surface == Surface.DRIVING)
    pick = rng.choice(len(rows), size=min(1500, len(rows)), replace=False)
    rc = np.stack([rows[pick], cols[pick]], axis=1)
    head = town.lane_heading[rc[:, 0], rc[:, 1]].astype(np.float64)
    xy = town.cell_center(rc)
    lane_xy = town.lane_xy.astype(np.float64)
    nearest = np.empty(len(xy), np.int64)
    dist = np.empty(len(xy))
    for i in range(0, len(xy), 250):  # brute-force nearest lane point, in chunks
        d = np.hypot(*(xy[i : i + 250, None, :] - lane_xy[None]).transpose(2, 0, 1))
        nearest[i : i + 250] = d.argmin(1)
        dist[i : i + 250] = d.min(1)
    lane_of = np.searchsorted(town.lane_offsets, nearest, side="right") - 1
    # cells near a lane centre, outside junction lanes (bidirectional cells have NaN)
    near = (dist < 0.3 * town.lane_width[nearest]) & ~town.lane_in_junction[lane_of]
    near &= ~np.isnan(head)
    assert near.sum() > 0.3 * len(xy)
    err = np.abs(np.angle(np.exp(1j * (head[near] - town.lane_yaw[nearest[near]]))))
    assert np.quantile(err, 0.99) < 0.1
    assert np.mean(err < 0.2) > 0.995


def test_unknown_town_lists_available():
    with pytest.raises(MapError, match="Town01, Town02, Town03, Town07"):
        load_town("Town99")
