"""The simulator's fast paths equal the straightforward computations they replace."""

import math

import numpy as np

from drlth.envs import make_vec
from drlth.sim.geometry import disc_allowed, disc_box_distance
from drlth.sim.kernels import disc_free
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
    outcomes = set()
    for i in range(3000):
        p = rng.uniform([-3.0, 0.0], [16.0, 16.0])
        r = float(rng.uniform(0.25, 0.35))
        n = i % 21
        got = disc_free(
            float(p[0]), float(p[1]), r, walkable, ox, oy, res, statics, placed, n, veh_pos,
            veh_active,
        )  # fmt: skip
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
