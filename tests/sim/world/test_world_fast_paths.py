"""The simulator's fast paths equal the straightforward computations they replace."""

import math

import numpy as np

from drlth.envs import make_vec
from drlth.sim.geometry import disc_allowed, disc_box_distance
from drlth.sim.kernels import SpawnArea, disc_free
from drlth.sim.traffic.static import _box_cells_ok


def test_sense_subset_writes_the_rows_a_full_sense_writes():
    env = make_vec("DRLTH/Town02-Task2-v0", 5, history=1, weather="random")
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(rng.uniform([0.0, -1.0], [2.0, 1.0], size=(5, 2)))
    w = env.core.world
    full = w.sensors.allocate(5)
    w.sense(*full)
    part = [np.full_like(a, 7) for a in full]
    rows = np.array([3, 0])
    w.sense_subset(rows, *part)
    for a, b in zip(full, part):
        np.testing.assert_array_equal(b[rows], a[rows])
        assert (np.delete(b, rows, axis=0) == 7).all()  # other rows untouched


def _disc_free_reference(p, r, walkable, ox, oy, res, statics, placed, veh_pos, veh_active):
    if not disc_allowed(p[0], p[1], r, walkable, ox, oy, res):
        return False
    for b in statics:
        if disc_box_distance(p[0], p[1], r + 0.1, b[0], b[1], b[2], b[3], b[4]) < 0.0:
            return False
    for q in placed:
        if (p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 < (r + q[2] + 0.1) ** 2:
            return False
    for k in range(veh_pos.shape[0]):
        if veh_active[k] and np.hypot(*(veh_pos[k] - p)) < 3.0 + r:
            return False
    return True


def test_disc_free_kernel_equals_the_python_reference():
    rng = np.random.default_rng(1)
    walkable = (rng.random((60, 70)) < 0.95).astype(np.uint8)
    ox, oy, res = -2.0, 1.0, 0.25
    statics = np.zeros((6, 5), np.float32)
    statics[:, 0] = rng.uniform(0, 15, 6)
    statics[:, 1] = rng.uniform(2, 15, 6)
    statics[:, 2] = rng.uniform(-3, 3, 6)
    statics[:, 3] = rng.uniform(0.2, 2.2, 6)
    statics[:, 4] = rng.uniform(0.2, 1.0, 6)
    placed = np.column_stack(
        [rng.uniform(0, 15, 20), rng.uniform(2, 15, 20), rng.uniform(0.2, 0.4, 20)]
    )
    veh_pos = rng.uniform(0, 15, (4, 2)).astype(np.float32)
    veh_active = np.array([True, False, True, True])
    area = SpawnArea(walkable, ox, oy, res, statics, veh_pos, veh_active)
    outcomes = set()
    for i in range(3000):
        p = rng.uniform([-3.0, 0.0], [16.0, 16.0])
        r = float(rng.uniform(0.25, 0.35))
        n = i % 21
        got = disc_free(float(p[0]), float(p[1]), r, area, placed, n)
        prior = [tuple(q) for q in placed[:n]]
        ref = _disc_free_reference(p, r, walkable, ox, oy, res, statics, prior, veh_pos, veh_active)
        assert got == ref
        outcomes.add(got)
    assert outcomes == {True, False}


def _box_cells_reference(box, allowed, origin, res):
    cx, cy, yaw, hl, hw = (float(v) for v in box)
    nu = max(int(math.ceil(2 * hl / (0.5 * res))), 1) + 1
    nv = max(int(math.ceil(2 * hw / (0.5 * res))), 1) + 1
    u, v = np.meshgrid(np.linspace(-hl, hl, nu), np.linspace(-hw, hw, nv), indexing="ij")
    c, s = math.cos(yaw), math.sin(yaw)
    col = np.floor((cx + c * u - s * v - origin[0]) / res).astype(np.int64)
    row = np.floor((cy + s * u + c * v - origin[1]) / res).astype(np.int64)
    ny, nx = allowed.shape
    if col.min() < 0 or row.min() < 0 or col.max() >= nx or row.max() >= ny:
        return False
    return bool(allowed[row, col].all())


def test_box_cells_kernel_equals_the_meshgrid_reference():
    rng = np.random.default_rng(2)
    allowed = rng.random((80, 90)) < 0.97
    origin, res = np.array([-3.3, 2.1]), 0.25
    outcomes = set()
    for i in range(3000):
        hw = 0.0 if i % 7 == 0 else rng.uniform(0, 1.2)
        box = np.array(
            [rng.uniform(-5, 25), rng.uniform(0, 25), rng.uniform(-4, 4), rng.uniform(0, 2.5), hw]
        )
        got = _box_cells_ok(box, allowed, origin, res)
        assert got == _box_cells_reference(box, allowed, origin, res)
        outcomes.add(got)
    assert outcomes == {True, False}


def test_pack_primitives_kernel_equals_the_array_code():
    """World._pack_primitives (one Numba pass) against the array code it replaced."""
    env = make_vec("DRLTH/Town02-Task2-v0", 4, history=1)
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step(rng.uniform([0.0, -1.0], [2.0, 1.0], size=(4, 2)))
    w = env.core.world
    w.static_active[1, 0] = False  # an inactive static obstacle too
    w._pack_primitives()
    tr, Mp, Mv = w.traffic, w.ped_pos.shape[1], w.traffic.veh_pos.shape[1]
    discs = np.zeros_like(w.discs)
    discs[:, :Mp, 0:2] = w.ped_pos
    discs[:, :Mp, 2] = np.where(w.ped_active, w.ped_radius, 0.0)
    discs[:, :Mp, 3] = w.config.ped_height
    discs[:, Mp:] = tr.cyclist_discs()
    boxes = np.zeros_like(w.boxes)
    boxes[:, :Mv] = tr.vehicle_boxes()
    boxes[:, Mv:, 0:5] = w.static_box
    boxes[:, Mv:, 3] = np.where(w.static_active, w.static_box[:, :, 3], 0.0)
    boxes[:, Mv:, 4] = np.where(w.static_active, w.static_box[:, :, 4], 0.0)
    boxes[:, Mv:, 5] = w.static_height
    np.testing.assert_array_equal(w.discs, discs)
    np.testing.assert_array_equal(w.boxes, boxes)


def test_ped_spot_kernel_equals_the_python_arithmetic_and_checks():
    from drlth.sim.layout import RouteSpots, SpotDraw, _ped_spot_free

    env = make_vec("DRLTH/Town02-Task2-v0", 2, history=1)
    env.reset(seed=1)
    w = env.core.world
    route = w.routes[0]
    pts, yaw = route.points, route.yaw
    normals = np.ascontiguousarray(np.stack([-np.sin(yaw), np.cos(yaw)], axis=1))
    ptl, nl = pts.tolist(), normals.tolist()
    s0, s1 = (float(v) for v in pts[0])
    statics = np.ascontiguousarray(w.static_box[0, w.static_active[0]])
    veh_pos, veh_active = w.traffic.veh_pos[0], w.traffic.veh_active[0]
    area = SpawnArea(w.walkable, w.ox, w.oy, w.res, statics, veh_pos, veh_active)
    spots = RouteSpots(pts, normals, s0, s1, w.config.spawn_clearance_m)
    rng = np.random.default_rng(3)
    placed = np.zeros((40, 3))
    n = 0
    outcomes = [0, 0]
    for _ in range(3000):
        k = int(rng.integers(len(pts)))
        r = float(rng.uniform(0.25, 0.35))
        if rng.random() < 0.5:  # along the route normal (the on-route and density draws)
            a = rng.uniform(-6.0, 6.0)
            bx = by = 0.0
            p0, p1 = ptl[k][0] + a * nl[k][0], ptl[k][1] + a * nl[k][1]
            on_normal = True
        else:  # in a direction (the off-route draws)
            ang = rng.uniform(0, 2 * np.pi)
            bx, by = np.cos(ang), np.sin(ang)
            a = rng.uniform(3.0, 20.0)
            p0, p1 = ptl[k][0] + float(a * bx), ptl[k][1] + float(a * by)
            on_normal = False
        want = np.hypot(p0 - s0, p1 - s1) >= w.config.spawn_clearance_m and disc_free(
            p0, p1, r, area, placed, n
        )
        draw = SpotDraw(k, a, bx, by, on_normal)
        got = _ped_spot_free(draw, spots, r, area, placed, n, 255)
        assert got == want
        outcomes[int(got)] += 1
        if got:
            assert tuple(placed[n]) == (p0, p1, r)  # bit for bit
            n = min(n + 1, placed.shape[0] - 1)
    assert min(outcomes) > 100


def test_keep_clear_rows_equal_the_list_form():
    from drlth.sim.layout import _discs

    rng = np.random.default_rng(0)
    b = rng.uniform(-50, 50, (7, 5)).astype(np.float32)
    head = [(1.5, -2.0, 6.0), (3.0, 4.0, 3.0)]
    want = np.asarray(
        head + [(q[0], q[1], float(np.hypot(q[3], q[4])) + 0.5) for q in b], np.float64
    )
    got = _discs(head, b[:, :2], np.hypot(b[:, 3], b[:, 4]).astype(np.float64) + 0.5)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    want = np.asarray(head + [(q[0], q[1], 3.0) for q in b[:, :2]], np.float64)
    assert np.array_equal(_discs(head, b[:, :2], 3.0), want)
    assert _discs(head, np.zeros((0, 2)), 1.2).shape == (2, 3)


def _reference_route(town, lanes, start_s, length, spacing):
    # scenario.route_from_lanes before its numpy calls were trimmed (the oracle)
    def resample(xy, step):
        seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        n = max(2, int(math.floor(s[-1] / step)) + 1)
        t = np.linspace(0.0, s[-1], n)
        return np.stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])], axis=1)

    pieces = []
    for k in lanes:
        a, b = int(town.lane_offsets[k]), int(town.lane_offsets[k + 1])
        pts = np.asarray(town.lane_xy[a:b], np.float64)
        if pieces and np.linalg.norm(pieces[-1][-1] - pts[0]) < 1e-6:
            pts = pts[1:]
        pieces.append(pts)
    xy = np.concatenate(pieces)
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    keep = (s >= start_s - 1e-9) & (s <= start_s + length + 1e-9)
    idx = np.nonzero(keep)[0]
    t0, t1 = start_s, min(start_s + length, s[-1])
    p0 = [np.interp(t0, s, xy[:, 0]), np.interp(t0, s, xy[:, 1])]
    p1 = [np.interp(t1, s, xy[:, 0]), np.interp(t1, s, xy[:, 1])]
    cut = np.concatenate([[p0], xy[idx], [p1]])
    cut = cut[np.concatenate([[True], np.linalg.norm(np.diff(cut, axis=0), axis=1) > 1e-6])]
    pts = resample(cut, 1.0)
    d = np.diff(pts, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    yaw = np.concatenate([yaw, yaw[-1:]])
    total = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    n_sub = max(1, int(math.ceil(total / spacing - 1e-6)))
    sg_s = np.minimum(np.arange(1, n_sub + 1) * spacing, total)
    ps = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    subgoals = np.stack([np.interp(sg_s, ps, pts[:, 0]), np.interp(sg_s, ps, pts[:, 1])], axis=1)
    return pts, yaw, subgoals, total


def test_route_from_lanes_equals_the_reference_bit_for_bit():
    from drlth.maps import load_town
    from drlth.sim.scenario import route_from_lanes

    rng = np.random.default_rng(11)
    for name in ("Town01", "Town03", "Town07"):
        town = load_town(name)
        for _ in range(40):
            lanes = [int(rng.integers(len(town.lane_length)))]
            for _ in range(int(rng.integers(0, 6))):  # random successors (or any lane)
                a, b = int(town.succ_offsets[lanes[-1]]), int(town.succ_offsets[lanes[-1] + 1])
                nxt = (
                    town.succ[rng.integers(a, b)] if b > a else rng.integers(len(town.lane_length))
                )
                lanes.append(int(nxt))
            start_s = float(rng.uniform(0.0, float(town.lane_length[lanes[0]])))
            length = float(rng.uniform(5.0, 300.0))
            spacing = float(rng.choice([1.0, 7.5, 10.0]))
            got = route_from_lanes(town, lanes, start_s, length, spacing)
            pts, yaw, subgoals, total = _reference_route(town, lanes, start_s, length, spacing)
            assert got.lanes == tuple(lanes) and got.length == total
            for a, b in ((got.points, pts), (got.yaw, yaw), (got.subgoals, subgoals)):
                assert a.dtype == b.dtype and np.array_equal(a, b)


def test_segs_kernel_equals_norm_and_cumsum():
    from drlth.sim.scenario import _segs

    rng = np.random.default_rng(12)
    for n in (1, 2, 3, 50, 400):
        xy = np.cumsum(rng.uniform(-1, 1, (n, 2)), axis=0) * rng.uniform(1e-3, 1e3)
        if n > 3:
            xy[2] = xy[1]  # a repeated point: a zero-length segment
        seg, s = _segs(xy)
        want = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        assert np.array_equal(seg, want)
        assert np.array_equal(s, np.concatenate([[0.0], np.cumsum(want)]))


def test_box_cells_kernel_on_cell_boundaries():
    # samples exactly on cell edges (grid-aligned boxes, yaw 0 or a right angle) next to a
    # single disallowed cell: catches a sample grid that is off by one sample or one cell
    # (the kernel's bit-exactness rests on doing the reference's operations in its order)
    rng = np.random.default_rng(8)
    origin, res = np.array([0.0, 0.0]), 0.25
    outcomes = set()
    for _ in range(1500):
        allowed = np.ones((40, 40), bool)
        allowed[rng.integers(10, 30), rng.integers(10, 30)] = False
        yaw = float(rng.choice([0.0, np.pi / 2, np.pi, -np.pi / 2, rng.uniform(-4, 4)]))
        box = np.array(
            [0.125 * rng.integers(30, 50), 0.125 * rng.integers(30, 50), yaw]
            + [0.125 * rng.integers(1, 12), 0.125 * rng.integers(1, 6)]
        )
        got = _box_cells_ok(box, allowed, origin, res)
        assert got == _box_cells_reference(box, allowed, origin, res)
        outcomes.add(got)
    assert outcomes == {True, False}


def _route_progress_reference(
    pose, subgoals, idx, n_sub, collision, goal_reach, sub_reach, sub_pass=0.0
):
    """World.step's array code before route_progress (the reference), plus the pass rule."""
    E = pose.shape[0]
    target = subgoals[np.arange(E), idx]
    d_target = np.hypot(target[:, 0] - pose[:, 0], target[:, 1] - pose[:, 1])
    last = idx >= n_sub - 1
    success = last & (d_target < goal_reach) & (collision == 0)
    nxt = subgoals[np.arange(E), np.minimum(idx + 1, subgoals.shape[1] - 1)]
    passed = np.einsum("ij,ij->i", pose[:, :2] - target, nxt - target) > 0.0
    switched = (~last) & ((d_target < sub_reach) | ((d_target < sub_pass) & passed))
    new_idx = np.where(switched, idx + 1, idx)
    new_target = subgoals[np.arange(E), new_idx]
    d_new = np.hypot(new_target[:, 0] - pose[:, 0], new_target[:, 1] - pose[:, 1])
    return d_target, switched, d_new, success, new_idx


def test_route_progress_kernel_equals_the_array_code_and_world_wrong_way():
    from drlth.sim.kernels import HeadingGrid, RouteOutcome, Subgoals, route_progress

    env = make_vec("DRLTH/Town02-Task2-v0", 40, history=1)
    env.reset(seed=3)
    w = env.core.world
    rng = np.random.default_rng(2)
    E = w.num_envs
    seen = np.zeros(5, bool)  # a switch, a success, a wrong way, a right way, a pass
    for it in range(10):
        sub_pass = 0.0 if it % 2 else 4.0
        # robots near their targets (switches and successes happen), some off the map
        idx = rng.integers(0, w.n_subgoals)
        idx[::3] = w.n_subgoals[::3] - 1  # at the last subgoal: successes
        target = w.subgoals[np.arange(E), idx]
        w.robot_pose[:, :2] = target + rng.normal(0.0, 2.5, (E, 2))
        w.robot_pose[:4, :2] = [[-1e4, 0.0], [0.0, 1e4], [1e5, 1e5], [-50.0, -50.0]]
        w.robot_pose[:, 2] = rng.uniform(-np.pi, np.pi, E)
        w.subgoal_index[:] = idx
        collision = rng.integers(0, 3, E).astype(np.int8)
        ref = _route_progress_reference(
            w.robot_pose, w.subgoals, idx, w.n_subgoals, collision, 1.5, 2.0, sub_pass
        )
        no_pass = _route_progress_reference(
            w.robot_pose, w.subgoals, idx, w.n_subgoals, collision, 1.5, 2.0
        )
        ref_wrong = w.wrong_way()
        out = RouteOutcome(
            np.empty(E), np.empty(E, bool), np.empty(E), np.empty(E, bool), np.empty(E, bool)
        )
        route_progress(
            w.robot_pose, Subgoals(w.subgoals, w.subgoal_index, w.n_subgoals), collision, 1.5,
            2.0, sub_pass, HeadingGrid(w.lane_heading, w.ox, w.oy, w.res), out,
        )  # fmt: skip
        for got, want in zip(out[:4], ref[:4]):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(w.subgoal_index, ref[4])
        np.testing.assert_array_equal(out[4], ref_wrong)
        seen |= [
            ref[1].any(),
            ref[3].any(),
            ref_wrong.any(),
            not ref_wrong.all(),
            (ref[1] & ~no_pass[1]).any(),  # switched by the pass rule only
        ]
    assert seen.all()


def test_route_outcome_fields_are_step_outcomes_in_its_order():
    # World.step passes a RouteOutcome on as StepOutcome(collision, min_ped, *progress, u=u)
    from dataclasses import fields

    from drlth.sim.kernels import RouteOutcome
    from drlth.sim.world import StepOutcome

    names = [f.name for f in fields(StepOutcome)]
    assert names[2:7] == ["d_target", "switched", "d_target_new", "success", "wrong_way"]
    assert RouteOutcome._fields == ("d_target", "switched", "d_new", "success", "wrong_way")


def test_uniform_as_low_plus_span_times_random_is_generator_uniform():
    # World._place_pedestrians draws uniforms this way: the same numbers and state
    rng_lo_hi = np.random.default_rng(1)
    lows = rng_lo_hi.uniform(-100.0, 100.0, 5000).tolist()
    spans = rng_lo_hi.uniform(0.0, 50.0, 5000).tolist()
    pairs = [(lo, lo + s) for lo, s in zip(lows, spans)]
    pairs += [(0, 30.0), (-0.5, 0.5), (-6.0, 6.0), (0, 2 * math.pi), (3.0, 20.0), (0.8, 1.5)]
    a, b = np.random.default_rng(7), np.random.default_rng(7)
    for lo, hi in pairs:
        assert a.uniform(lo, hi) == lo + (hi - lo) * b.random()
    assert a.bit_generator.state == b.bit_generator.state


def test_a_reset_leaves_the_other_envs_pedestrians_alone():
    # after a step, blocked pedestrians keep their flag until the next step clears it; a
    # reset of another env must not redraw their goals (the env's trajectory would then
    # depend on what the rest of the batch does)
    env = make_vec("DRLTH/Town02-Task2-v0", 3, history=1)
    env.reset(seed=5)
    w = env.core.world
    w.ped_blocked[1, :5] = True
    w.ped_blocked[2, 3] = True
    goal, count = w.ped_goal.copy(), w.ped_goal_count.copy()
    w.reset_env(0, np.random.default_rng(1))
    np.testing.assert_array_equal(w.ped_goal[1:], goal[1:])
    np.testing.assert_array_equal(w.ped_goal_count[1:], count[1:])
    assert (w.ped_goal_count[0] > 0).any()  # env 0's pedestrians got their first goals
