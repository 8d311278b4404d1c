"""Metrics on hand-made trajectories and the interval formulas against known values."""

import math

import numpy as np
import pytest

from drlth.eval.metrics import episode_metrics, summarize, wrap_angle
from drlth.eval.stats import bootstrap_mean_ci, wilson_interval

DT = 0.1


def _unicycle(v, w, steps, dt=DT):
    """Exact integration of constant (v, w) from the origin: K + 1 rows."""
    t = np.arange(steps + 1) * dt
    yaw = w * t
    if w == 0:
        x, y = v * t, np.zeros_like(t)
    else:
        x, y = v / w * np.sin(yaw), v / w * (1 - np.cos(yaw))
    vv = np.full(steps + 1, v)
    ww = np.full(steps + 1, w)
    vv[0] = ww[0] = 0.0  # at reset the robot stands still
    return t, x, y, wrap_angle(yaw), vv, ww


def test_straight_line():
    t, x, y, yaw, v, w = _unicycle(1.5, 0.0, 40)
    m = episode_metrics(t, x, y, yaw, v, w, "success")
    assert m.steps == 40
    assert m.time_s == pytest.approx(4.0)
    assert m.path_length_m == pytest.approx(6.0)  # 1.5 m/s * 4 s
    assert m.alv == pytest.approx(1.5)  # the reset row (v = 0) is not a control step
    assert m.aav == 0.0 and m.ps == 0.0 and m.ps_per_m == 0.0


def test_full_circle():
    # w = 0.5 rad/s for 4 pi s: one full turn of radius 2 m, heading wraps around pi.
    steps = int(round(4 * math.pi / DT))
    t, x, y, yaw, v, w = _unicycle(1.0, 0.5, steps)
    m = episode_metrics(t, x, y, yaw, v, w, "success")
    assert m.alv == pytest.approx(1.0)
    assert m.aav == pytest.approx(0.5)
    assert m.ps == pytest.approx(0.05, rel=1e-9)  # 0.5 rad/s * 0.1 s, wrap handled
    # chord length of a 0.05 rad arc of radius 2 is 4 sin(0.025)
    assert m.path_length_m == pytest.approx(steps * 4 * math.sin(0.025))
    assert m.ps_per_m == pytest.approx(0.05 / (4 * math.sin(0.025)))


def test_turning_negative_w_counts_magnitude():
    t, x, y, yaw, v, w = _unicycle(1.0, -0.8, 30)
    m = episode_metrics(t, x, y, yaw, v, w, "timeout")
    assert m.aav == pytest.approx(0.8)
    assert m.ps == pytest.approx(0.08)


def test_stop():
    t = np.arange(11) * DT
    z = np.zeros(11)
    m = episode_metrics(t, z + 3.0, z - 1.0, z + 0.7, z, z, "timeout")
    assert m.path_length_m == 0.0 and m.alv == 0.0 and m.ps == 0.0
    assert math.isnan(m.ps_per_m)  # no path: per-metre smoothness undefined
    assert m.time_s == pytest.approx(1.0)


def test_zigzag():
    # heading alternates +0.1 / -0.1 rad: each step after the first turns 0.2 rad
    yaw = np.array([0.0, 0.1, -0.1, 0.1, -0.1])
    x = np.arange(5.0)
    y = np.zeros(5)
    t = np.arange(5) * DT
    v = np.array([0, 1, 2, 1, 2.0])
    w = np.array([0, 1, -2, 2, -2.0])
    m = episode_metrics(t, x, y, yaw, v, w, "collision", "pedestrian")
    assert m.ps == pytest.approx((0.1 + 0.2 + 0.2 + 0.2) / 4)
    assert m.ps_per_m == pytest.approx(0.7 / 4.0)
    assert m.alv == pytest.approx(1.5)
    assert m.aav == pytest.approx(1.75)
    assert m.collision == "pedestrian"


def test_pedestrian_distance_and_discomfort():
    t = np.arange(5) * DT
    z = np.zeros(5)
    d = np.array([5.0, 0.4, np.inf, 0.2, 0.6])  # row 0 is the reset row
    m = episode_metrics(t, z, z, z, z, z, "success", min_ped_dist=d)
    assert m.min_ped_dist_m == pytest.approx(0.2)
    assert m.discomfort_freq == pytest.approx(2 / 4)
    m2 = episode_metrics(t, z, z, z, z, z, "success")
    assert m2.min_ped_dist_m == math.inf and m2.discomfort_freq == 0.0


def test_unknown_outcome_rejected():
    with pytest.raises(ValueError, match="outcome"):
        episode_metrics([0, 1], [0, 0], [0, 0], [0, 0], [0, 0], [0, 0], "crashed")


def _row(outcome, time_s, alv=1.0, collision=""):
    return dict(
        outcome=outcome,
        collision=collision,
        time_s=time_s,
        alv=alv,
        aav=0.1,
        ps=0.02,
        ps_per_m=0.01,
        path_length_m=10.0,
        min_ped_dist_m=1.0,
        discomfort_freq=0.0,
    )


def test_summarize_counts_and_success_only_means():
    rows = [
        _row("success", 10.0, 1.0),
        _row("success", 20.0, 2.0),
        _row("collision", 3.0, 0.5, "vehicle"),
        _row("timeout", 60.0, 0.1),
    ]
    s = summarize(rows)
    assert (s["episodes"], s["success"], s["collision"], s["timeout"]) == (4, 2, 1, 1)
    assert s["sr"] == 0.5
    assert (s["sr_lo"], s["sr_hi"]) == wilson_interval(2, 4)
    assert s["at_s"] == pytest.approx(15.0)  # successes only
    assert s["alv"] == pytest.approx(1.5)
    assert s["collision_vehicle"] == 1 and s["collision_pedestrian"] == 0
    assert s["at_s_lo"] >= 10.0 and s["at_s_hi"] <= 20.0


def test_wilson_known_values():
    # published values of the Wilson score interval (z = 1.96)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson_interval(19, 20) == pytest.approx((0.7639, 0.9911), abs=1e-4)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_bootstrap_deterministic_and_matches_reference():
    x = np.array([3.1, 1.7, 4.4, 1.05, 5.9, 9.3, 2.6, 6.2])
    a = bootstrap_mean_ci(x, seed=7, n_resamples=500)
    assert a == bootstrap_mean_ci(x, seed=7, n_resamples=500)
    assert a != bootstrap_mean_ci(x, seed=8, n_resamples=500)
    # slow obvious reference with the same generator stream
    rng = np.random.default_rng(7)
    idx = rng.integers(0, x.size, size=(500, x.size))
    means = sorted(float(np.mean([x[i] for i in row])) for row in idx)
    assert a == pytest.approx(tuple(np.quantile(means, [0.025, 0.975])))
    assert a[0] < x.mean() < a[1]
    assert bootstrap_mean_ci([2.5], seed=0) == (2.5, 2.5)
    assert all(math.isnan(v) for v in bootstrap_mean_ci([np.nan], seed=0))
