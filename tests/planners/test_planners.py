"""Classical planners: bounded finite actions, reaching a goal, avoiding obstacles."""

import math

import numpy as np
import pytest

from drlth.envs.robot import footprint_distance
from drlth.envs.toy import ToyScene, ToySceneConfig
from drlth.errors import ConfigError, SensorDataError
from drlth.planners import PLANNERS, make_planner
from drlth.planners.dwa import unicycle_rollout
from drlth.planners.orca import orca_line, solve_orca


def _random_obs(rng):
    agents = np.zeros((32, 7), dtype=np.float32)
    n = rng.integers(0, 32)
    agents[:n, :2] = rng.uniform(-15, 15, (n, 2))
    agents[:n, 2:4] = rng.uniform(-3, 3, (n, 2))
    agents[:n, 4] = rng.uniform(0.2, 2.5, n)
    agents[:n, 5] = rng.integers(1, 5, n)
    agents[:n, 6] = 1
    ang = rng.uniform(-np.pi, np.pi)
    return {
        "goal": np.array([rng.uniform(0, 40), np.cos(ang), np.sin(ang)], np.float32),
        "velocity": np.array([rng.uniform(0, 2), rng.uniform(-1, 1)], np.float32),
        "ranges": rng.uniform(0.0, 15.0, 360).astype(np.float32),
        "agents": agents,
    }


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_actions_finite_and_bounded(name):
    rng = np.random.default_rng(3)
    p = make_planner(name)
    p.reset(0)
    for _ in range(30):
        a = p.act(_random_obs(rng))
        assert a.shape == (2,) and a.dtype == np.float32
        assert np.all(np.isfinite(a))
        assert 0.0 <= a[0] <= 2.0 and -1.0 <= a[1] <= 1.0
    # robot inside an agent: still a finite bounded command
    obs = _random_obs(rng)
    obs["agents"][0] = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    a = p.act(obs)
    assert np.all(np.isfinite(a)) and 0 <= a[0] <= 2 and abs(a[1]) <= 1


def _drive(planner, scene, seed=0):
    obs, info = scene.reset(seed=seed)
    planner.reset(seed)
    for _ in range(2000):
        obs, _, term, trunc, info = scene.step(planner.act(obs))
        if term or trunc:
            return info
    raise AssertionError("episode did not end")


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_reaches_goal_in_empty_scene(name):
    info = _drive(make_planner(name), ToyScene(ToySceneConfig(goal_distance_m=20.0)))
    assert info["outcome"] == "success"
    assert info["t"] < 20.0 / 1.5  # close to full speed on a straight route


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_reaches_goal_behind_robot(name):
    scene = ToyScene(ToySceneConfig(goal_distance_m=-12.0, time_limit_s=40.0))
    assert _drive(make_planner(name), scene)["outcome"] == "success"


@pytest.mark.parametrize("name", ["dwa", "orca"])
def test_avoids_static_disc_that_route_hits(name):
    cfg = ToySceneConfig(goal_distance_m=20.0, static=((10.0, 0.2, 0.5),))
    assert _drive(make_planner("route"), ToyScene(cfg))["collision"] == "static"
    assert _drive(make_planner(name), ToyScene(cfg))["outcome"] == "success"


def test_missing_keys_and_unknown_planner_are_clear_errors():
    with pytest.raises(SensorDataError, match="ranges"):
        make_planner("dwa").act({"goal": np.array([1, 1, 0.0]), "velocity": np.zeros(2)})
    with pytest.raises(ConfigError, match="unknown planner"):
        make_planner("teb")
    with pytest.raises(ConfigError, match="horizon"):
        make_planner("dwa", horizon=3.0)


def test_footprint_distance_hand_values():
    # box 2.2 x 1.5 at the origin, heading 0
    assert footprint_distance(3.1, 0.0, 0, 0, 0) == pytest.approx(2.0)
    assert footprint_distance(0.0, -2.75, 0, 0, 0) == pytest.approx(2.0)
    assert footprint_distance(4.1, 4.75, 0, 0, 0) == pytest.approx(5.0)  # corner: 3-4-5
    assert footprint_distance(0.5, 0.5, 0, 0, 0) == 0.0
    # rotated by 90 degrees the long side lies along y
    assert footprint_distance(0.0, 3.1, 0, 0, math.pi / 2) == pytest.approx(2.0)


def test_rollout_closed_form():
    x, y, yaw = unicycle_rollout(np.array([1.0, 1.0]), np.array([0.0, 0.5]), np.array([math.pi]))
    assert (x[0, 0], y[0, 0]) == pytest.approx((math.pi, 0.0))
    # half circle of radius 2 after pi/0.5 ... at t = pi: yaw = pi/2, quarter turn
    assert (x[1, 0], y[1, 0], yaw[1, 0]) == pytest.approx((2.0, 2.0, math.pi / 2))


def test_orca_head_on_constraint():
    # agent 5 m ahead, closing at 2 m/s; combined radius 1 m, tau 3 s.
    pt, d = orca_line((5.0, 0.2), (2.0, 0.0), 1.0, 3.0, 0.1, (1.0, 0.0), 0.5)
    # the preferred velocity (straight on at 1 m/s) must be outside the half-plane
    assert d[0] * (pt[1] - 0.0) - d[1] * (pt[0] - 1.0) > 0.0
    v = solve_orca([(pt, d)], (1.0, 0.0), 2.0)
    assert d[0] * (pt[1] - v[1]) - d[1] * (pt[0] - v[0]) <= 1e-9  # new velocity permitted
    assert math.hypot(*v) <= 2.0 + 1e-9
    # no constraint: the preferred velocity is returned, clipped to the speed disc
    assert solve_orca([], (3.0, 4.0), 2.0) == pytest.approx((1.2, 1.6))


def test_drop_agent_hits_only_on_pedestrian_and_cyclist_discs():
    from drlth.planners.dwa import drop_agent_hits

    pts = np.array([[3.0, 0.0], [3.4, 0.0], [0.0, 5.0], [6.0, 0.0], [3.7, 0.0]])
    # px, py, vx, vy, radius, class: a pedestrian at (3, 0) r 0.3, a vehicle disc at (0, 5)
    discs = np.array([[3.0, 0.0, 1.0, 0.0, 0.3, 1.0], [0.0, 5.0, 2.0, 0.0, 1.0, 3.0]])
    kept = drop_agent_hits(pts, discs, 0.15)
    # (3, 0) inside, (3.4, 0) 0.1 m outside the disc: dropped; (3.7, 0) 0.4 m out: kept
    assert kept.tolist() == [[0.0, 5.0], [6.0, 0.0], [3.7, 0.0]]
    assert drop_agent_hits(pts, discs, -1.0).shape == (5, 2)
    assert drop_agent_hits(pts, discs[1:], 0.15).shape == (5, 2)
