"""ORCA port vs pyrvo (same RVO2 C++ core) on random states, plus edge cases.

Tolerance: new velocities must agree within atol 1e-5 m/s (float32 rounding of
values of order 1); the port follows RVO2's float32 operation order, so in
practice they agree bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from _rvo_oracle import add_agents, make_sim, rvo_new_velocities

from drlth.errors import ConfigError, SensorDataError
from drlth.sim.crowd import OrcaParams, box_polygons, build_obstacles, orca_step, orca_velocities

ATOL = 1e-5  # [m/s]
PARAMS = OrcaParams(
    neighbor_dist=4.0, max_neighbors=5, time_horizon=2.0, time_horizon_obst=1.5, dt=0.25
)


def random_state(rng, n_env, n_agent, half_size, overlap=False):
    """Random positions (without overlap unless asked), velocities, radii, speeds."""
    radius = rng.uniform(0.2, 0.4, (n_env, n_agent)).astype(np.float32)
    pos = np.zeros((n_env, n_agent, 2), np.float32)
    for e in range(n_env):
        k = 0
        while k < n_agent:
            p = rng.uniform(-half_size, half_size, 2)
            d = np.linalg.norm(pos[e, :k] - p, axis=1) - radius[e, :k] - radius[e, k]
            if overlap or k == 0 or d.min() > 0.0:
                pos[e, k] = p
                k += 1
    vel = rng.uniform(-1.0, 1.0, (n_env, n_agent, 2)).astype(np.float32)
    pref = rng.uniform(-1.5, 1.5, (n_env, n_agent, 2)).astype(np.float32)
    max_speed = rng.uniform(0.8, 1.5, (n_env, n_agent)).astype(np.float32)
    return pos, vel, pref, radius, max_speed


def random_boxes(rng, n_env, n_box, half_size):
    box = np.zeros((n_env, n_box, 5))
    box[..., 0:2] = rng.uniform(-half_size, half_size, (n_env, n_box, 2))
    box[..., 2] = rng.uniform(-np.pi, np.pi, (n_env, n_box))
    box[..., 3] = rng.uniform(0.3, 1.5, (n_env, n_box))
    box[..., 4] = rng.uniform(0.2, 0.8, (n_env, n_box))
    return box


def compare_batch(pos, vel, pref, radius, max_speed, params, polygons=None, static_box=None):
    """Our batched velocities vs pyrvo env by env; returns the worst error."""
    n_env, n_agent = pos.shape[:2]
    obstacles = None
    per_env = [[] for _ in range(n_env)]
    if static_box is not None or polygons is not None:
        obstacles = build_obstacles(static_box, polygons)
        if static_box is not None:
            per_env = box_polygons(static_box)
        if polygons is not None:
            per_env = [a + list(b) for a, b in zip(per_env, polygons)]
    active = np.ones((n_env, n_agent), bool)
    ours = orca_velocities(
        pos, vel, pref, radius, max_speed, active, params, obstacles=obstacles
    )  # fmt: skip
    worst = 0.0
    for e in range(n_env):
        ref = rvo_new_velocities(
            params, pos[e], vel[e], pref[e], radius[e], max_speed[e], per_env[e]
        )  # fmt: skip
        assert np.all(np.isfinite(ref))
        np.testing.assert_allclose(ours[e], ref, rtol=0, atol=ATOL, err_msg=f"env {e}")
        worst = max(worst, float(np.abs(ours[e] - ref).max()))
    return ours, worst


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_agents_only_match_pyrvo(seed):
    rng = np.random.default_rng(seed)
    state = random_state(rng, n_env=8, n_agent=14, half_size=3.0)
    ours, _ = compare_batch(*state, PARAMS)
    # The state is crowded enough that ORCA changes most velocities.
    moved = np.linalg.norm(ours - np.asarray(state[2]), axis=-1) > 1e-3
    assert moved.mean() > 0.3


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_with_box_obstacles_match_pyrvo(seed):
    rng = np.random.default_rng(seed)
    state = random_state(rng, n_env=8, n_agent=10, half_size=3.5)
    boxes = random_boxes(rng, 8, 4, 3.0)
    # Unused slot (half-length 0) must be skipped.
    boxes[:, -1, 3] = 0.0
    compare_batch(*state, PARAMS, static_box=boxes)


def test_with_polylines_and_nonconvex_polygon_match_pyrvo():
    rng = np.random.default_rng(6)
    state = random_state(rng, n_env=6, n_agent=10, half_size=3.0)
    # A non-convex "L" (counter-clockwise) and a two-sided wall made of segments.
    ell = np.array([[-1, -1], [1, -1], [1, -0.4], [-0.4, -0.4], [-0.4, 1], [-1, 1]], np.float32)
    wall = np.array([[-3, 2.5], [0, 2.8], [3, 2.5]], np.float32)
    segments = [wall[k : k + 2] for k in range(len(wall) - 1)]
    polys = [[ell + rng.uniform(-1, 1, 2).astype(np.float32), *segments] for _ in range(6)]
    compare_batch(*state, PARAMS, polygons=polys)


def test_colliding_states_match_pyrvo():
    # Overlapping agents (the 1/dt cut-off) and agents inside obstacles.
    rng = np.random.default_rng(7)
    state = random_state(rng, n_env=8, n_agent=12, half_size=1.5, overlap=True)
    boxes = random_boxes(rng, 8, 2, 1.5)
    compare_batch(*state, PARAMS, static_box=boxes)


def test_infeasible_lp_uses_3d_fallback_like_pyrvo():
    # A tight ring of fast agents all heading to the centre: the 2-D program
    # fails for most of them and RVO2 falls back to the 3-D program.
    n = 12
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pos = (np.stack([np.cos(ang), np.sin(ang)], 1) * 0.9).astype(np.float32)[None]
    vel = (-pos / 0.9 * 1.2).astype(np.float32)
    radius = np.full((1, n), 0.25, np.float32)
    max_speed = np.full((1, n), 1.2, np.float32)
    params = OrcaParams(neighbor_dist=5.0, max_neighbors=10, time_horizon=3.0,
                        time_horizon_obst=3.0, dt=0.1)  # fmt: skip
    sim = make_sim(params)
    add_agents(sim, params, pos[0], vel[0], vel[0], radius[0], max_speed[0])
    ours, _ = compare_batch(pos, vel, vel, radius, max_speed, params)
    # Agents slow down or turn: no one keeps heading straight at full speed.
    assert np.all(np.einsum("mk,mk->m", ours[0], vel[0]) < 0.9 * 1.2**2)


def test_obstacle_structure_matches_pyrvo():
    rng = np.random.default_rng(8)
    boxes = random_boxes(rng, 1, 6, 3.0)
    obs = build_obstacles(boxes)
    sim = make_sim(PARAMS, box_polygons(boxes)[0])
    n = sim.get_num_obstacle_vertices()
    assert n > 24  # the k-d tree cut some edges
    assert obs.count[0] == n
    pts = np.array([sim.get_obstacle_vertex(k).to_tuple() for k in range(n)], np.float32)
    np.testing.assert_array_equal(obs.point[0, :n], pts)
    nxt = [sim.get_next_obstacle_vertex(k) for k in range(n)]
    prv = [sim.get_prev_obstacle_vertex(k) for k in range(n)]
    np.testing.assert_array_equal(obs.next[0, :n], nxt)
    np.testing.assert_array_equal(obs.prev[0, :n], prv)
    # Every edge sits in exactly one tree node.
    assert sorted(obs.tree_edge[0, :n].tolist()) == list(range(n))


def test_tree_that_outgrows_its_first_edge_buffer_matches_pyrvo():
    # 40 crossing segments (seed 8): the k-d tree's edge lists overflow the kernel's first
    # buffer (4 * capacity + 64 ids) in the attempt that succeeds, so the copy into the
    # grown buffer decides the tree (checked by running the kernel's Python function).
    rng = np.random.default_rng(8)
    segments = [rng.uniform(-10, 10, (2, 2)).astype(np.float32) for _ in range(40)]
    obs = build_obstacles(polygons=[segments])
    sim = make_sim(PARAMS, segments)
    n = sim.get_num_obstacle_vertices()
    assert n == obs.count[0] == 648
    pts = np.array([sim.get_obstacle_vertex(k).to_tuple() for k in range(n)], np.float32)
    np.testing.assert_array_equal(obs.point[0, :n], pts)
    assert sorted(obs.tree_edge[0, :n].tolist()) == list(range(n))
    state = random_state(np.random.default_rng(9), n_env=1, n_agent=16, half_size=8.0)
    compare_batch(*state, PARAMS, polygons=[segments])


def test_multi_step_trajectory_matches_pyrvo():
    rng = np.random.default_rng(9)
    pos, vel, _, radius, max_speed = random_state(rng, 1, 10, 3.0)
    goals = -pos  # swap through the centre
    boxes = random_boxes(rng, 1, 2, 1.0)
    obs = build_obstacles(boxes)
    sim = make_sim(PARAMS, box_polygons(boxes)[0])
    add_agents(sim, PARAMS, pos[0], vel[0], vel[0], radius[0], max_speed[0])
    active = np.ones((1, 10), bool)
    for _ in range(12):
        d = goals - pos
        pref = (d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1.0)).astype(np.float32)
        for i in range(10):
            sim.set_agent_pref_velocity(i, (float(pref[0, i, 0]), float(pref[0, i, 1])))
        sim.do_step()
        pos, vel = orca_step(pos, vel, pref, radius, max_speed, active, PARAMS, obstacles=obs)
        ref_pos = np.array([sim.get_agent_position(i).to_tuple() for i in range(10)], np.float32)
        ref_vel = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(10)], np.float32)
        np.testing.assert_allclose(vel[0], ref_vel, rtol=0, atol=ATOL)
        np.testing.assert_allclose(pos[0], ref_pos, rtol=0, atol=1e-4)


def test_single_agent_takes_preferred_velocity_clipped():
    pos = np.zeros((2, 1, 2), np.float32)
    vel = np.zeros((2, 1, 2), np.float32)
    pref = np.array([[[0.3, 0.4]], [[3.0, 4.0]]], np.float32)
    radius = np.full((2, 1), 0.3, np.float32)
    vmax = np.full((2, 1), 1.0, np.float32)
    out = orca_velocities(pos, vel, pref, radius, vmax, np.ones((2, 1), bool), PARAMS)
    np.testing.assert_allclose(out[0, 0], [0.3, 0.4], atol=1e-7)
    np.testing.assert_allclose(out[1, 0], [0.6, 0.8], atol=1e-6)  # on the max-speed circle
    ref = rvo_new_velocities(PARAMS, pos[1], vel[1], pref[1], radius[1], vmax[1])
    np.testing.assert_allclose(out[1], ref, atol=ATOL)


def test_coincident_agents():
    radius = np.full((1, 2), 0.3, np.float32)
    vmax = np.full((1, 2), 1.0, np.float32)
    pos = np.zeros((1, 2, 2), np.float32)
    # Different velocities: RVO2 is well defined; we agree with it.
    vel = np.array([[[0.5, 0.0], [-0.2, 0.1]]], np.float32)
    compare_batch(pos, vel, vel.copy(), radius, vmax, PARAMS)
    # Equal velocities: RVO2 divides 0 by 0, its ORCA line is NaN, no comparison
    # ever fails, and the pair stays stuck on top of each other; we separate it.
    vel = np.zeros((1, 2, 2), np.float32)
    ref = rvo_new_velocities(PARAMS, pos[0], vel[0], vel[0], radius[0], vmax[0])
    np.testing.assert_array_equal(ref, 0.0)
    out = orca_velocities(pos, vel, vel, radius, vmax, np.ones((1, 2), bool), PARAMS)
    assert np.all(np.isfinite(out))
    assert out[0, 0, 0] > 0.0 > out[0, 1, 0]


def test_inactive_slots_are_ignored():
    rng = np.random.default_rng(10)
    pos, vel, pref, radius, vmax = random_state(rng, 1, 12, 2.5)
    active = np.ones((1, 12), bool)
    active[0, [1, 4, 9]] = False
    out = orca_velocities(pos, vel, pref, radius, vmax, active, PARAMS)
    keep = active[0]
    ref = rvo_new_velocities(
        PARAMS, pos[0, keep], vel[0, keep], pref[0, keep], radius[0, keep], vmax[0, keep]
    )  # fmt: skip
    np.testing.assert_allclose(out[0, keep], ref, atol=ATOL)
    np.testing.assert_array_equal(out[0, ~keep], 0.0)
    # Moving an inactive agent onto an active one changes nothing.
    pos2 = pos.copy()
    pos2[0, 1] = pos[0, 0]
    out2 = orca_velocities(pos2, vel, pref, radius, vmax, active, PARAMS)
    np.testing.assert_array_equal(out2, out)


def _one_line_lp(direction, point, pref, vmax):
    """Closest velocity to pref in {left of the line} within the disc (one line)."""
    d = np.asarray(direction, np.float64)
    p = np.asarray(point, np.float64)
    v = np.asarray(pref, np.float64)
    if np.linalg.norm(v) > vmax:
        v = v / np.linalg.norm(v) * vmax
    if d[0] * (p[1] - v[1]) - d[1] * (p[0] - v[0]) <= 0.0:
        return v
    t = d @ (np.asarray(pref, np.float64) - p)
    half = np.sqrt(vmax**2 - (p @ p - (p @ d) ** 2))
    t = np.clip(t, -(p @ d) - half, -(p @ d) + half)
    return p + t * d


def test_external_agent_full_responsibility():
    # One pedestrian, one external agent ahead: RVO2's cooperative line passes
    # through v + u/2; against a non-cooperating agent it must pass through v + u.
    pos = np.array([[[0.0, 0.0]]], np.float32)
    vel = np.array([[[1.0, 0.0]]], np.float32)
    pref = vel.copy()
    radius = np.full((1, 1), 0.3, np.float32)
    vmax = np.full((1, 1), 1.5, np.float32)
    ext_pos = np.array([[[2.0, 0.2]]], np.float32)
    ext_vel = np.array([[[-0.5, 0.0]]], np.float32)
    ext_radius = np.full((1, 1), 0.4, np.float32)
    sim = make_sim(PARAMS)
    two = np.concatenate([pos[0], ext_pos[0]])
    two_vel = np.concatenate([vel[0], ext_vel[0]])
    add_agents(sim, PARAMS, two, two_vel, two_vel, np.array([0.3, 0.4]), np.array([1.5, 1.5]))
    sim.do_step()
    direction, point = sim.get_agent_orca_line(0, 0)
    u = 2.0 * (np.array(point) - vel[0, 0])
    expected = _one_line_lp(direction, vel[0, 0] + u, pref[0, 0], 1.5)
    half_share = np.array(sim.get_agent_velocity(0).to_tuple())
    kw = dict(ext_pos=ext_pos, ext_vel=ext_vel, ext_radius=ext_radius)
    out = orca_velocities(pos, vel, pref, radius, vmax, np.ones((1, 1), bool), PARAMS, **kw)
    np.testing.assert_allclose(out[0, 0], expected, atol=ATOL)
    assert np.linalg.norm(expected - half_share) > 0.05  # the two shares really differ
    # The robot (ext 0) is invisible to a pedestrian that ignores it, and an
    # inactive external agent is invisible to all.
    free = orca_velocities(pos, vel, pref, radius, vmax, np.ones((1, 1), bool), PARAMS,
                           ped_ignore_robot=np.ones((1, 1), bool), **kw)  # fmt: skip
    np.testing.assert_allclose(free[0, 0], [1.0, 0.0], atol=1e-7)
    off = orca_velocities(pos, vel, pref, radius, vmax, np.ones((1, 1), bool), PARAMS,
                          ext_active=np.zeros((1, 1), bool), **kw)  # fmt: skip
    np.testing.assert_allclose(off[0, 0], [1.0, 0.0], atol=1e-7)


def test_ignore_robot_only_hides_ext_zero():
    pos = np.array([[[0.0, 0.0]]], np.float32)
    vel = np.array([[[1.0, 0.0]]], np.float32)
    args = (pos, vel, vel, np.full((1, 1), 0.3, np.float32), np.full((1, 1), 1.5, np.float32),
            np.ones((1, 1), bool), PARAMS)  # fmt: skip
    ext_pos = np.array([[[50.0, 0.0], [2.0, 0.1]]], np.float32)  # robot far, vehicle near
    ext_vel = np.zeros((1, 2, 2), np.float32)
    ext_radius = np.full((1, 2), 0.4, np.float32)
    ignoring = orca_velocities(*args, ext_pos=ext_pos, ext_vel=ext_vel, ext_radius=ext_radius,
                               ped_ignore_robot=np.ones((1, 1), bool))  # fmt: skip
    seeing = orca_velocities(*args, ext_pos=ext_pos, ext_vel=ext_vel, ext_radius=ext_radius)
    np.testing.assert_array_equal(ignoring, seeing)  # ext 1 still avoided by both
    assert abs(seeing[0, 0, 1]) > 0.05


def test_dense_crowd_with_robot_stays_finite_and_under_max_speed():
    rng = np.random.default_rng(11)
    pos, vel, pref, radius, vmax = random_state(rng, 4, 60, 5.0, overlap=True)
    ext_pos = rng.uniform(-5, 5, (4, 3, 2)).astype(np.float32)
    boxes = random_boxes(rng, 4, 5, 5.0)
    out = orca_velocities(pos, vel, pref, radius, vmax, np.ones((4, 60), bool), OrcaParams(),
                          obstacles=build_obstacles(boxes), ext_pos=ext_pos,
                          ext_radius=np.full((4, 3), 0.5, np.float32))  # fmt: skip
    assert np.all(np.isfinite(out))
    ratio = np.linalg.norm(out, axis=-1) / vmax
    assert ratio.max() <= 1 + 1e-4, ratio.max()  # float32 LP lands a hair outside the disc


def test_bad_inputs_raise_clear_errors():
    pos = np.zeros((1, 3, 2), np.float32)
    good = (np.zeros((1, 3, 2)), np.zeros((1, 3, 2)), np.ones((1, 3)), np.ones((1, 3)),
            np.ones((1, 3), bool))  # fmt: skip
    with pytest.raises(SensorDataError, match="radius"):
        orca_velocities(pos, good[0], good[1], np.ones((1, 4)), *good[3:], PARAMS)
    with pytest.raises(SensorDataError, match="pos"):
        orca_velocities(np.zeros((3, 2)), *good, PARAMS)
    with pytest.raises(ConfigError, match="dt"):
        OrcaParams(dt=10.0)
    with pytest.raises(ConfigError, match="neighbor_dist"):
        OrcaParams(neighbor_dist=-1.0)


def test_obstacle_query_skips_an_edge_of_zero_float32_length():
    # A k-d tree split within ~1e-19 m of a vertex leaves an edge whose float32 length
    # squared is 0; RVO2's query divided 0 by it (ZeroDivisionError in physics_step, found
    # by tools/repro_sim_crash.py). Such an edge is a point: it is skipped, and a real edge
    # of the same tree is still found.
    from drlth.sim.crowd.orca_obstacles import OrcaObstacles, _obstacle_neighbors

    f32 = np.float32
    o_pt = np.array([[[1.0, 0.0], [1.0, 1e-24], [2.0, 1.0], [2.0, -1.0]]], f32)
    assert (o_pt[0, 1, 1] - o_pt[0, 0, 1]) ** 2 == 0.0  # underflows in float32
    o_next = np.array([[1, 0, 3, 2]], np.int64)
    t_edge = np.array([[0, 2]], np.int64)  # node 0: the degenerate edge; node 1: x = 2
    t_left = np.array([[1, -1]], np.int64)
    t_right = np.array([[1, -1]], np.int64)
    nb = np.zeros(8, np.int64)
    nb_d = np.zeros(8, f32)
    stack = np.zeros((16, 2), np.int64)
    unused = np.zeros((1, 4), np.int64)
    obst = OrcaObstacles(
        o_pt, np.zeros_like(o_pt), o_next, unused, unused.astype(bool), np.array([2]),
        t_edge, t_left, t_right,
    )  # fmt: skip
    n = _obstacle_neighbors(0, f32(1.5), f32(0.0), f32(4.0), obst, nb, nb_d, stack)
    assert n == 1 and nb[0] == 2
    assert nb_d[0] == pytest.approx(0.25)


def test_an_edge_below_float32_resolution_is_seen_as_its_vertex():
    # A segment 1e-8 m long at the origin, seen from (5, -3): float32 rounds o - p to the
    # same value at both of its ends, so in velocity space the cut-off segment between its
    # ends has length 0 and RVO2's projection on it divides 0 by 0 (ZeroDivisionError
    # before the fix in this serial call; the prange of orca_velocities, compiled
    # differently, got a NaN there instead). Such edges come from a k-d tree cut next to a
    # vertex, or from the input, near coordinate 0. The edge is its vertex (RVO2's
    # obstacle1 == obstacle2): the ORCA line is that of a segment 1e-4 m long, which
    # float32 resolves.
    from drlth.sim.crowd.orca_obstacles import (
        MovingDisc,
        OrcaObstacles,
        _obstacle_lines,
        _obstacle_neighbors,
    )

    f32 = np.float32
    px, py, vx, vy, r = f32(5.0), f32(-3.0), f32(-1.2), f32(0.7), f32(0.3)  # towards it
    inv_tho = f32(0.2)  # time_horizon_obst 5 s, max speed 1.5 m/s: range 7.8 m

    def lines_of(length):
        o = build_obstacles(polygons=[[np.array([[0.0, 0.0], [length, 0.0]], f32)]])
        nb = np.zeros(8, np.int64)
        nb_d = np.zeros(8, f32)
        stack = np.zeros((16, 2), np.int64)
        obst = OrcaObstacles(
            o.point, o.direction, o.next, o.prev, o.convex, o.count, o.tree_edge,
            o.tree_left, o.tree_right,
        )  # fmt: skip
        n_nb = _obstacle_neighbors(0, px, py, f32(7.8**2), obst, nb, nb_d, stack)
        assert n_nb == 1 and nb[0] == 0  # the side facing the agent
        lines = np.zeros((8, 4), f32)
        n = _obstacle_lines(0, MovingDisc(px, py, vx, vy, r), inv_tho, obst, nb, n_nb, lines)
        return lines[:n]

    tiny = lines_of(1e-8)
    assert tiny.shape == (1, 4) and np.all(np.isfinite(tiny))
    np.testing.assert_allclose(tiny, lines_of(1e-4), atol=1e-5)
