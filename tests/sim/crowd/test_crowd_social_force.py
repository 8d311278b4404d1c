"""Social force: closed-form relaxation, deflection, distance decay, no overlap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drlth.errors import ConfigError
from drlth.sim.crowd import SocialForceParams, build_obstacles, social_force_velocities
from drlth.sim.crowd.social_force import SocialForceCoefs, pair_force

P = SocialForceParams()
C = SocialForceCoefs.of(P)  # A 5.1, lambda 2, gamma 0.35, n 2, n' 3


def _arrays(pos, vel, pref, radius=0.3, vmax=2.0):
    pos = np.asarray(pos, np.float32)[None]
    m = pos.shape[1]
    return (pos, np.asarray(vel, np.float32)[None], np.asarray(pref, np.float32)[None],
            np.full((1, m), radius, np.float32), np.full((1, m), vmax, np.float32),
            np.ones((1, m), bool))  # fmt: skip


def test_relaxes_to_preferred_velocity_with_time_constant():
    # Alone, dv/dt = (v0 - v) / tau: v(t) = v0 + (v(0) - v0) exp(-t / tau).
    pos, vel, pref, r, vmax, act = _arrays([[0, 0]], [[0.0, 0.0]], [[1.2, -0.5]])
    t = 0.0
    for _ in range(10):
        vel = social_force_velocities(pos, vel, pref, r, vmax, act, P)
        t += P.dt
        expected = np.array([1.2, -0.5]) * (1.0 - math.exp(-t / P.tau))
        np.testing.assert_allclose(vel[0, 0], expected, atol=1e-6)
    # After one time constant, 63.2 % of the way.
    p2 = SocialForceParams(dt=0.5)
    v1 = social_force_velocities(pos, np.zeros_like(pref), pref, r, vmax, act, p2)
    np.testing.assert_allclose(v1[0, 0, 0], 1.2 * (1 - math.exp(-1.0)), atol=1e-6)


def test_head_on_agents_deflect_and_pass():
    pos, vel, pref, r, vmax, act = _arrays([[0, 0], [8, 0.1]], [[1, 0], [-1, 0]], [[1, 0], [-1, 0]])
    min_gap = np.inf
    for _ in range(100):
        vel = social_force_velocities(pos, vel, pref, r, vmax, act, P)
        pos = pos + vel * np.float32(P.dt)
        min_gap = min(min_gap, float(np.linalg.norm(pos[0, 0] - pos[0, 1])) - 0.6)
    assert pos[0, 0, 0] > 8.0 and pos[0, 1, 0] < 0.0  # they passed each other
    assert pos[0, 0, 1] < -0.1 and pos[0, 1, 1] > 0.2  # each stepped aside, away from the other
    assert min_gap > 0.0


def test_repulsion_decreases_with_distance():
    gaps = np.linspace(0.0, 3.0, 31)
    for rv in ([0.0, 0.0], [1.5, 0.0], [1.0, 0.4]):
        mags = [math.hypot(*pair_force(1.0, 0.0, g, rv[0], rv[1], C)) for g in gaps]
        assert np.all(np.diff(mags) < 0.0)
    # At zero gap, standing still, straight on: exactly -A along e.
    fx, fy = pair_force(1.0, 0.0, 0.0, 0.0, 0.0, C)
    assert fx == pytest.approx(-5.1) and fy == pytest.approx(0.0)


def test_force_uses_body_gap_not_centre_distance():
    # Same centre distance, bigger bodies: stronger push (PySocialForce ignores radii).
    args = ([[0, 0], [1.0, 0]], [[0, 0], [0, 0]], [[0, 0], [0, 0]])
    small = social_force_velocities(*_arrays(*args, radius=0.1), P)
    big = social_force_velocities(*_arrays(*args, radius=0.4), P)
    assert big[0, 0, 0] < small[0, 0, 0] < 0.0


def test_converging_crowd_does_not_overlap():
    rng = np.random.default_rng(0)
    grid = np.stack(np.meshgrid(np.arange(8), np.arange(5)), -1).reshape(-1, 2) * 0.8
    pos = (grid + rng.uniform(-0.05, 0.05, grid.shape)).astype(np.float32)[None]
    m = pos.shape[1]
    centre = pos.mean(axis=1, keepdims=True)
    vel = np.zeros_like(pos)
    r = np.full((1, m), 0.3, np.float32)
    vmax = np.full((1, m), 1.5, np.float32)
    act = np.ones((1, m), bool)
    worst = np.inf
    for _ in range(60):
        d = centre - pos
        pref = 1.3 * d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-6)
        vel = social_force_velocities(pos, vel, pref.astype(np.float32), r, vmax, act, P)
        pos = pos + vel * np.float32(P.dt)
        dist = np.linalg.norm(pos[0, :, None] - pos[0, None], axis=-1) + np.eye(m) * 9
        worst = min(worst, float((dist - 0.6).min()))
    assert worst > -1e-3  # the guard keeps bodies apart (up to float rounding)


def test_wall_repels_and_is_not_crossed():
    # Agent walks straight at a box; it must stop short of the surface.
    obs = build_obstacles(np.array([[[3.0, 0.0, 0.0, 0.5, 2.0]]]))
    pos, vel, pref, r, vmax, act = _arrays([[0, 0.0]], [[1, 0]], [[1.0, 0]])
    for _ in range(80):
        vel = social_force_velocities(pos, vel, pref, r, vmax, act, P, obstacles=obs)
        pos = pos + vel * np.float32(P.dt)
        assert pos[0, 0, 0] + 0.3 <= 2.5 + 1e-4
    assert pos[0, 0, 0] > 1.5  # it still got close


def test_robot_ignored_only_by_flagged_pedestrians():
    pos, vel, pref, r, vmax, act = _arrays([[0, 0]], [[0, 0]], [[0, 0]])
    kw = dict(ext_pos=np.array([[[0.8, 0.0]]], np.float32),
              ext_radius=np.full((1, 1), 0.3, np.float32))  # fmt: skip
    seen = social_force_velocities(pos, vel, pref, r, vmax, act, P, **kw)
    blind = social_force_velocities(pos, vel, pref, r, vmax, act, P,
                                    ped_ignore_robot=np.ones((1, 1), bool), **kw)  # fmt: skip
    assert seen[0, 0, 0] < -0.1
    np.testing.assert_array_equal(blind, 0.0)


def test_params_are_validated():
    with pytest.raises(ConfigError, match="tau"):
        SocialForceParams(tau=0.0)
    with pytest.raises(ConfigError, match="ped_factor"):
        SocialForceParams(ped_factor=-1.0)
