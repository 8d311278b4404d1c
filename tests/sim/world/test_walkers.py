"""The CARLA-like walker model (drlth.sim.walkers) and the robot's actuator model."""

import json
import math

import numpy as np
import pytest

from drlth.errors import ConfigError
from drlth.maps.town import Surface
from drlth.sim.geometry import disc_walkable, point_allowed, point_walkable
from drlth.sim.scenario import task_scenario
from drlth.sim.walkers import (
    PERM_ROAD,
    PERM_SIDEWALK,
    WALK_CROSSWALK,
    WALK_ROAD,
    WALK_SHOULDER,
    WALK_SIDEWALK,
    walk_levels,
)
from drlth.sim.world import World, WorldConfig

S = Surface


def _synthetic_surface():
    """A 40 x 60 raster (0.5 m cells): a horizontal road with sidewalks, a junction
    at its right end, a road with no sidewalk (void beside it) in the lower rows."""
    s = np.full((40, 60), S.VOID, np.uint8)
    s[10:12, :] = S.SIDEWALK  # y 5.0-6.0
    s[12:13, :] = S.SHOULDER
    s[13:21, :] = S.DRIVING  # 4 m of carriageway
    s[21:23, :] = S.SIDEWALK
    s[10:23, 50:] = S.JUNCTION
    s[30:38, :] = S.DRIVING  # a road without sidewalks
    return s


def test_walk_levels_of_a_synthetic_town():
    s = _synthetic_surface()
    lv = walk_levels(s, 0.5, crosswalk_m=4.0, edge_m=1.0)
    assert lv[0, 0] == 0 and lv[25, 10] == 0
    assert lv[10, 5] == WALK_SIDEWALK and lv[22, 5] == WALK_SIDEWALK
    assert lv[12, 5] == WALK_SHOULDER
    assert lv[16, 5] == WALK_ROAD  # mid-block carriageway
    # the 4 m (8 cells) in front of the junction are the crosswalk, the junction is road
    assert (lv[13:21, 42:50] == WALK_CROSSWALK).all()
    assert (lv[13:21, 41] == WALK_ROAD).all()
    assert (lv[13:21, 50:] == WALK_ROAD).all()
    # the road without sidewalk: its outer 1 m (2 cells) on both sides is the road edge
    assert (lv[30:32, :40] == WALK_SHOULDER).all() and (lv[36:38, :40] == WALK_SHOULDER).all()
    assert (lv[32:36, 5] == WALK_ROAD).all()


def test_point_walkable_is_point_allowed_at_full_permission():
    lv = walk_levels(_synthetic_surface(), 0.5)
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(-1, 31, (400, 2)):
        assert point_walkable(x, y, lv, 0.0, 0.0, 0.5, 255) == point_allowed(
            x, y, lv, 0.0, 0.0, 0.5
        )
        inside = 0 <= x < 30 and 0 <= y < 20
        want = inside and 0 < lv[int(y // 0.5), int(x // 0.5)] <= PERM_SIDEWALK
        assert point_walkable(x, y, lv, 0.0, 0.0, 0.5, PERM_SIDEWALK) == want


def _levels_visited(scenario, seeds, steps=200, envs=4):
    """Per walk level, the pedestrian-steps on it; and the violations of permissions."""
    world = World(scenario, envs)
    counts = np.zeros(5, np.int64)
    bad = 0
    for k in range(0, len(seeds), envs):
        for e in range(envs):
            world.reset_env(e, np.random.default_rng(seeds[(k + e) % len(seeds)]))
        for _ in range(steps):
            world.step(np.tile([[0.0, 0.0]], (envs, 1)))
            for e in range(envs):
                for i in np.nonzero(world.ped_active[e])[0]:
                    p, r = world.ped_pos[e, i], world.ped_radius[e, i]
                    col = int(math.floor((p[0] - world.ox) / world.res))
                    row = int(math.floor((p[1] - world.oy) / world.res))
                    counts[world.walkable[row, col]] += 1
                    lv = int(world.ped_level[e, i])
                    if not disc_walkable(
                        p[0], p[1], r, world.walkable, world.ox, world.oy, world.res, lv
                    ):
                        bad += 1
    return counts, bad


def test_sidewalk_walkers_cross_only_at_crossings_without_a_crossing_share():
    sc = task_scenario("Town02", 2, cross_factor=0.0)
    counts, bad = _levels_visited(sc, [3, 4, 5, 6])
    assert bad == 0
    assert counts[0] == 0
    assert counts[WALK_ROAD] == 0  # no pedestrian-step on the road between crossings
    assert counts[WALK_SIDEWALK] > 0.9 * counts.sum()


def test_the_crossing_share_sends_walkers_across_the_road():
    sc = task_scenario("Town02", 2, cross_factor=1.0)
    counts, bad = _levels_visited(sc, [3, 4, 5, 6])
    assert bad == 0
    assert counts[WALK_ROAD] > 0.01 * counts.sum()


def test_sidewalk_homes_are_on_sidewalks():
    world = World(task_scenario("Town02", 2), 2)
    for seed in range(6):
        world.reset_env(0, np.random.default_rng(seed))
        M = world.scenario.pedestrians
        for i in range(M):
            h = world.ped_home[0, i]
            assert point_walkable(h[0], h[1], world.walkable, world.ox, world.oy, world.res, 1)
        assert (world.ped_level[0, :M] <= PERM_ROAD).all()


def test_road_crowd_permits_every_walkable_cell():
    world = World(task_scenario("Town02", 2, crowd="road"), 1)
    world.reset_env(0, np.random.default_rng(0))
    assert (world.ped_level[0] == PERM_ROAD).all()
    for _ in range(30):
        world.step(np.array([[0.0, 0.0]]))
    assert (world.ped_level[0] == PERM_ROAD).all()


def test_same_seed_same_sidewalk_episode():
    def run():
        w = World(task_scenario("Town02", 2, cross_factor=0.3), 1)
        w.reset_env(0, np.random.default_rng(11))
        out = []
        for _ in range(60):
            w.step(np.array([[1.0, 0.1]]))
            out.append(w.ped_pos[0].copy())
        return np.array(out), w.ped_level[0].copy()

    a, la = run()
    b, lb = run()
    assert np.array_equal(a, b) and np.array_equal(la, lb)


def test_sim_info_exposure_of_the_road_crowd_exceeds_the_sidewalk_crowd(capsys):
    from drlth.cli.main import main

    recs = {}
    for crowd in ("sidewalk", "road"):
        argv = ["sim", "info", "--town", "Town02", "--task", "2", "--seeds", "2"]
        assert main(argv + ["--crowd", crowd, "--exposure", "2", "--json"]) == 0
        recs[crowd] = json.loads(capsys.readouterr().out)
    side, road = recs["sidewalk"]["exposure"], recs["road"]["exposure"]
    assert recs["road"]["crowd"] == "road" and side["episodes"] == 2
    assert road["entries_per_100m"] > 3 * side["entries_per_100m"]
    assert road["near_route_share"] > side["near_route_share"]
    assert road["on_road_share"] > 0.3 > side["on_road_share"]


def test_scenario_rejects_bad_walker_settings():
    with pytest.raises(ConfigError, match="crowd"):
        task_scenario("Town02", 1, crowd="park")
    with pytest.raises(ConfigError, match="cross_factor"):
        task_scenario("Town02", 1, cross_factor=1.5)


# ------------------------------------------------------------------ actuator


def test_actuator_lag_and_limits():
    cfg = WorldConfig()
    gain = 1.0 - math.exp(-cfg.control_dt / cfg.actuator_tau_s)
    z = np.zeros(3)
    v, w = cfg.actuate(z, z, np.array([2.0, 0.05, 0.0]), np.array([1.0, 0.02, -1.0]))
    # large steps are capped by the acceleration limits, small ones follow the lag
    assert v[0] == pytest.approx(cfg.accel_v * cfg.control_dt)
    assert v[1] == pytest.approx(gain * 0.05)
    assert w[0] == pytest.approx(cfg.accel_w * cfg.control_dt)
    assert w[1] == pytest.approx(gain * 0.02)
    assert w[2] == pytest.approx(-cfg.accel_w * cfg.control_dt)
    # braking is limited by the deceleration
    v2, _ = cfg.actuate(np.array([2.0]), np.zeros(1), np.zeros(1), np.zeros(1))
    assert v2[0] == pytest.approx(2.0 - cfg.decel_v * cfg.control_dt)
    ideal = WorldConfig(actuator="ideal")
    v3, w3 = ideal.actuate(z, z, np.array([2.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    assert v3[0] == 2.0 and w3[0] == 1.0
    with pytest.raises(ConfigError):
        WorldConfig(actuator="magic")


def test_u_is_the_robots_own_acceleration():
    world = World(task_scenario("Town02", 1, pedestrians=0, cyclists=0, vehicles=0), 1)
    world.reset_env(0, np.random.default_rng(0))
    vs = [0.0]
    for k in range(30):
        cmd = 2.0 if k < 20 else 0.0
        out = world.step(np.array([[cmd, 0.0]]))
        vs.append(float(world.robot_v[0]))
        assert out.u[0] == pytest.approx((vs[-1] - vs[-2]) / world.config.control_dt)
        assert -world.config.decel_v - 1e-9 <= out.u[0] <= world.config.accel_v + 1e-9
    assert vs[20] == pytest.approx(2.0, abs=0.05)  # reached after ~1.4 s, held
    assert vs[21] < vs[20]
