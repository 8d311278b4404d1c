"""Subgoals in curves (``ScenarioConfig.subgoal_max_deviation_m``, ``curve_subgoals``)."""

import math

import numpy as np
import pytest

from drlth.errors import ConfigError
from drlth.maps import load_town
from drlth.sim.scenario import ScenarioConfig, curve_subgoals, sample_route


def _arc_route(radius: float, straight: float):
    """A straight run of ``straight`` m, a 90 deg left turn of ``radius``, another straight,
    as points 1 m apart with their arc lengths."""
    a = np.stack([np.arange(0.0, straight), np.zeros(int(straight))], axis=1)
    n = int(math.ceil(0.5 * math.pi * radius))
    th = np.linspace(0.0, 0.5 * math.pi, n + 1)
    b = np.stack([straight + radius * np.sin(th), radius * (1.0 - np.cos(th))], axis=1)
    c = np.stack(
        [np.full(int(straight), straight + radius), radius + 1.0 + np.arange(0.0, straight)],
        axis=1,
    )
    pts = np.concatenate([a, b, c])
    ps = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    return pts, ps


def _max_chord_deviation(pts, ps, s_targets):
    """Largest distance of a route point from the chord between consecutive targets
    (the start, then each subgoal): a slow loop."""
    worst = 0.0
    prev = 0.0
    for b in s_targets:
        p = np.array([np.interp(prev, ps, pts[:, 0]), np.interp(prev, ps, pts[:, 1])])
        q = np.array([np.interp(b, ps, pts[:, 0]), np.interp(b, ps, pts[:, 1])])
        for i in range(len(pts)):
            if prev < ps[i] < b:
                d, r = q - p, pts[i] - p
                worst = max(worst, abs(d[0] * r[1] - d[1] * r[0]) / np.hypot(*d))
        prev = b
    return worst


def test_a_straight_route_gets_no_extra_subgoal():
    pts = np.stack([np.arange(0.0, 60.0), np.zeros(60)], axis=1)
    ps = pts[:, 0].copy()
    sg = np.array([10.0, 20.0, 30.0, 40.0, 50.0, 59.0])
    np.testing.assert_array_equal(curve_subgoals(pts, ps, sg, 0.5), sg)


@pytest.mark.parametrize("radius", [4.0, 7.0, 12.0])
def test_a_turn_gets_subgoals_whose_chords_keep_to_the_route(radius):
    pts, ps = _arc_route(radius, 20.0)
    sg = np.minimum(np.arange(1, int(ps[-1] // 10) + 2) * 10.0, ps[-1])
    # 10 m chords across the turn stray by far more than 0.5 m
    assert _max_chord_deviation(pts, ps, sg) > 1.0
    out = curve_subgoals(pts, ps, sg, 0.5)
    assert set(sg.tolist()) <= set(out.tolist())  # the regular subgoals all stay
    assert np.all(np.diff(out) > 0)
    assert len(out) > len(sg)
    assert _max_chord_deviation(pts, ps, out) <= 0.5 + 1e-9
    # the added subgoals lie in the turn (arc length 20 .. 20 + its length), not on the straights
    new = np.setdiff1d(out, sg)
    assert np.all((new > 20.0 - 10.0) & (new < 20.0 + 0.5 * math.pi * radius + 10.0))


def test_town_routes_keep_their_points_and_regular_subgoals():
    town = load_town("Town03")
    added = 0
    for seed in range(20):
        plain = sample_route(town, np.random.default_rng(seed), 120.0, 10.0)
        curved = sample_route(town, np.random.default_rng(seed), 120.0, 10.0, max_deviation=0.5)
        np.testing.assert_array_equal(plain.points, curved.points)  # the same random route
        np.testing.assert_array_equal(curved.subgoals[-1], plain.subgoals[-1])
        for g in plain.subgoals:
            assert np.min(np.hypot(*(curved.subgoals - g).T)) < 1e-9
        added += len(curved.subgoals) - len(plain.subgoals)
    assert added > 0  # Town03's routes turn at junctions


def test_max_deviation_is_validated():
    with pytest.raises(ConfigError, match="subgoal_max_deviation_m"):
        ScenarioConfig(subgoal_max_deviation_m=0.0)
    with pytest.raises(ConfigError, match="subgoal_max_deviation_m"):
        ScenarioConfig(subgoal_max_deviation_m=float("nan"))
    assert ScenarioConfig(subgoal_max_deviation_m=None).subgoal_max_deviation_m is None
