"""Occluder raster: Chebyshev clearance and the leaping DDA tracer vs brute force."""

import math

import numpy as np
from sensor_reference import occluder_cells, ray_cells

from drlth.sim.sensors.raster import (
    Ray,
    chebyshev_clearance,
    pack_map,
    trace_occluders,
    trace_occluders4,
)


def test_pack_map_bits():
    d = np.array([[1, 0], [1, 0]], bool)
    o = np.array([[0, 0], [1, 1]], np.uint8)
    assert pack_map(d, o).tolist() == [[1, 0], [3, 2]]


def test_chebyshev_clearance_matches_brute_force():
    rng = np.random.default_rng(1)
    code = pack_map(np.zeros((23, 31), bool), rng.random((23, 31)) < 0.03)
    got = chebyshev_clearance(code)
    rows, cols = np.nonzero(code & 2)
    ii, jj = np.mgrid[0:23, 0:31]
    cheb = np.maximum(abs(ii[..., None] - rows), abs(jj[..., None] - cols)).min(-1)
    np.testing.assert_array_equal(got, np.minimum(cheb, 255))


def test_chebyshev_clearance_without_occluders_is_far():
    got = chebyshev_clearance(pack_map(np.ones((5, 6), bool), np.zeros((5, 6))))
    assert (got == 255).all()


def test_trace_matches_brute_force_rays():
    rng = np.random.default_rng(2)
    occ = rng.random((60, 50)) < 0.02
    occ[20:25, 10:14] = True
    code = pack_map(np.zeros(occ.shape, bool), occ)
    clear = chebyshev_clearance(code)
    cells = occluder_cells(occ, (0.0, 0.0), 1.0)
    n_hit = 0
    for _ in range(400):
        # origins inside and outside the raster
        o = rng.uniform([-10, -10], [60, 70])
        a = rng.uniform(-math.pi, math.pi)
        d = np.array([math.cos(a), math.sin(a)])
        tmax = 40.0
        ref = ray_cells(o, d, cells, 1.0, tmax)
        ref = min(ref, tmax)
        got = trace_occluders(o[0], o[1], d[0], d[1], tmax, clear)
        assert abs(got - ref) < 1e-9, (o, a, got, ref)
        n_hit += ref < tmax
    assert n_hit > 100  # the rays do meet occluders


def test_trace_axis_aligned_rays_hit_cell_faces():
    occ = np.zeros((10, 10), bool)
    occ[5, 7] = True
    code = pack_map(np.zeros_like(occ), occ)
    clear = chebyshev_clearance(code)
    assert trace_occluders(0.5, 5.5, 1.0, 0.0, 20.0, clear) == 6.5
    assert trace_occluders(7.5, 0.25, 0.0, 1.0, 20.0, clear) == 4.75
    assert trace_occluders(7.5, 9.5, 0.0, -1.0, 20.0, clear) == 3.5
    assert trace_occluders(0.5, 5.5, -1.0, 0.0, 20.0, clear) == 20.0
    assert trace_occluders(7.2, 5.3, 1.0, 0.0, 20.0, clear) == 0.0


def test_trace4_equals_four_single_traces_bit_for_bit():
    rng = np.random.default_rng(3)
    occ = rng.random((60, 50)) < 0.03
    occ[20:25, 10:14] = True
    clear = chebyshev_clearance(pack_map(np.zeros(occ.shape, bool), occ))
    n_hit = 0
    for _ in range(300):
        o = rng.uniform([-10, -10], [60, 70])
        a = rng.uniform(-math.pi, math.pi, 4)
        a[1] = a[0] + 1e-3  # neighbouring beams, as the sensors trace them
        a[2] = round(a[2] / (math.pi / 2)) * (math.pi / 2)  # axis-aligned
        d = np.stack([np.cos(a), np.sin(a)], 1)
        d[2] = np.round(d[2])
        tmax = rng.choice([-1.0, 0.0, 0.5, 15.0, 40.0, 80.0], 4)
        rays = [Ray(d[i, 0], d[i, 1], tmax[i]) for i in range(4)]
        got = trace_occluders4(o[0], o[1], *rays, clear)
        for i in range(4):
            ref = trace_occluders(o[0], o[1], d[i, 0], d[i, 1], tmax[i], clear)
            assert got[i] == ref, (o, d[i], tmax[i], got[i], ref)
            n_hit += ref < tmax[i]
    assert n_hit > 100
