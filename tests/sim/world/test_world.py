"""World-level properties: agents never end inside static geometry, spawning, routes."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drlth.errors import SpawnError
from drlth.sim.geometry import disc_allowed, disc_box_distance, disc_walkable
from drlth.sim.scenario import TABLE_I, density_scenario, sample_route, task_scenario
from drlth.sim.world import World, WorldConfig

_WORLD = {}


def _world():
    if "w" not in _WORLD:
        _WORLD["w"] = World(task_scenario("Town02", 2), 2)
    return _WORLD["w"]


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000), st.floats(0.0, 2.0), st.floats(-1.0, 1.0))
def test_no_agent_ends_inside_static_geometry(seed, v, w):
    world = _world()
    for e in range(2):
        world.reset_env(e, np.random.default_rng(seed + e))
    a = np.array([[v, w], [2.0 - v, -w]], np.float32)
    for _ in range(40):
        world.step(a)
        for e in range(2):
            boxes = world.static_box[e, world.static_active[e]]
            for i in np.nonzero(world.ped_active[e])[0]:
                p, r = world.ped_pos[e, i], world.ped_radius[e, i]
                assert disc_allowed(p[0], p[1], r, world.walkable, world.ox, world.oy, world.res)
                # and inside the area its current leg allows (sidewalk walkers: no road)
                lv = world.ped_level[e, i]
                assert disc_walkable(
                    p[0], p[1], r, world.walkable, world.ox, world.oy, world.res, lv
                )
                for b in boxes:
                    assert disc_box_distance(p[0], p[1], r, *b) >= -1e-5
            tr = world.traffic
            for i in np.nonzero(tr.cyc_active[e])[0]:
                p, r = tr.cyc_pos[e, i], tr.cyc_radius[e, i]
                for b in boxes:
                    assert disc_box_distance(p[0], p[1], r, *b) >= -1e-5


def test_routes_match_table_i_lengths_within_10_percent():
    from drlth.maps import load_town

    for town_name in ("Town01", "Town02", "Town03", "Town07"):
        town = load_town(town_name)
        for task in (1, 2):
            sc = task_scenario(town_name, task)
            rng = np.random.default_rng(0)
            lengths = []
            for _ in range(30):
                L = sc.route_length_m * (1 + sc.route_spread * rng.uniform(-1, 1))
                r = sample_route(town, rng, L, sc.subgoal_spacing_m)
                lengths.append(r.length)
                # subgoals every 10 m, last one is the route end
                assert np.allclose(r.subgoals[-1], r.points[-1])
                gaps = np.linalg.norm(np.diff(r.subgoals, axis=0), axis=1)
                assert np.all(gaps <= sc.subgoal_spacing_m + 1e-6)
                # every route point lies on drivable ground
                cells = town.world_to_cell(r.points)
                assert town.drivable[cells[:, 0], cells[:, 1]].all()
            target = TABLE_I[(town_name, task)][3]
            assert abs(np.mean(lengths) - target) / target < 0.10


@pytest.mark.parametrize("crowd", ["road", "sidewalk"])
def test_pedestrians_crowd_the_road_where_the_robot_drives(crowd):
    world = World(task_scenario("Town02", 2, crowd=crowd), 1)
    on_road = []
    for seed in range(5):
        world.reset_env(0, np.random.default_rng(seed))
        pts = world.routes[0].points
        P = world.ped_pos[0]
        d = np.min(np.linalg.norm(P[:, None, :] - pts[None], axis=2), axis=1)
        cells = world.town.world_to_cell(P)
        road = world.drivable[cells[:, 0], cells[:, 1]] > 0
        on_road.append(np.mean(road & (d < 6.0)))
    if crowd == "road":  # a third of the crowd stands or walks on the route's road
        assert np.mean(on_road) > 0.3
    else:  # the sidewalk crowd starts on sidewalks
        assert np.mean(on_road) == 0.0


def test_same_seed_same_world_trajectories():
    def run(seed):
        world = World(task_scenario("Town02", 2), 1)
        world.reset_env(0, np.random.default_rng(seed))
        out = []
        for _ in range(30):
            world.step(np.array([[1.0, 0.1]], np.float32))
            out.append(np.concatenate([world.ped_pos[0].ravel(), world.traffic.veh_pos[0].ravel()]))
        return np.array(out)

    np.testing.assert_array_equal(run(7), run(7))


def test_spawn_failure_is_bounded_and_named():
    # 300 pedestrians on the 240 m^2 density segment cannot all be placed apart
    world = World(density_scenario(0.5, pedestrians=300), 1, WorldConfig(max_spawn_attempts=20))
    with pytest.raises(SpawnError, match=r"pedestrian \d+ of 300.*does not fit"):
        world.reset_env(0, np.random.default_rng(0))
