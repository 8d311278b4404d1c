"""Crowd-model registry, obstacle builder errors, and the no-torch rule."""

from __future__ import annotations

import inspect
import subprocess
import sys

import numpy as np
import pytest

from drlth.config import load_dataclass
from drlth.errors import ConfigError, MapError
from drlth.sim.crowd import (
    CROWD_MODELS,
    OrcaParams,
    box_polygons,
    build_obstacles,
    get_crowd_model,
)


def test_registry_models_share_one_signature_and_run():
    assert set(CROWD_MODELS) == {"orca", "social_force"}
    sigs = {n: list(inspect.signature(m.velocities).parameters) for n, m in CROWD_MODELS.items()}
    assert sigs["orca"] == sigs["social_force"]
    rng = np.random.default_rng(0)
    pos = rng.uniform(-2, 2, (2, 6, 2)).astype(np.float32)
    pref = rng.uniform(-1, 1, (2, 6, 2)).astype(np.float32)
    obs = build_obstacles(np.array([[[3, 0, 0, 0.5, 0.5]], [[0, 3, 0.3, 1, 0.2]]]))
    for name, model in CROWD_MODELS.items():
        params = load_dataclass(model.params_cls, {"dt": 0.1})
        out = model.velocities(pos, np.zeros_like(pos), pref, np.full((2, 6), 0.3),
                               np.full((2, 6), 1.5), np.ones((2, 6), bool), params,
                               obstacles=obs)  # fmt: skip
        assert out.shape == (2, 6, 2) and out.dtype == np.float32, name
        assert np.all(np.isfinite(out)) and np.abs(out).max() > 0.05, name


def test_unknown_model_and_unknown_key_are_config_errors():
    with pytest.raises(ConfigError, match="social_force"):
        get_crowd_model("rvo3")
    with pytest.raises(ConfigError, match="time_horizn"):
        load_dataclass(OrcaParams, {"time_horizn": 3.0})


def test_box_polygons_are_counter_clockwise_and_skip_unused_slots():
    box = np.array([[[1.0, 2.0, 0.7, 2.0, 1.0], [0, 0, 0, 0.0, 0.0]]])
    polys = box_polygons(box)
    assert len(polys) == 1 and len(polys[0]) == 1
    p = polys[0][0].astype(np.float64)
    area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    assert area == pytest.approx(2 * 2.0 * 2 * 1.0, rel=1e-5)  # positive = CCW, 4 hl hw
    np.testing.assert_allclose(p.mean(axis=0), [1.0, 2.0], atol=1e-6)
    obs = build_obstacles(box)
    assert obs.count[0] == 4 and obs.convex[0, :4].all()
    np.testing.assert_allclose(np.linalg.norm(obs.direction[0, :4], axis=1), 1.0, atol=1e-6)


def test_obstacle_builder_errors():
    with pytest.raises(MapError, match="shape"):
        build_obstacles(np.zeros((2, 3, 4)))
    with pytest.raises(MapError, match="non-finite"):
        build_obstacles(np.full((1, 1, 5), np.nan))
    with pytest.raises(MapError, match="K>=2"):
        build_obstacles(polygons=[[np.zeros((1, 2))]])
    with pytest.raises(MapError, match="zero-length"):
        build_obstacles(polygons=[[np.array([[0, 0], [1, 0], [1, 0]])]])
    with pytest.raises(MapError, match="envs"):
        build_obstacles(np.zeros((2, 1, 5)), polygons=[[]])
    assert build_obstacles(num_envs=3).count.tolist() == [0, 0, 0]


def test_many_cuts_keep_a_consistent_structure():
    # A comb of thin boxes crossed by a long one forces many k-d tree cuts.
    boxes = [[x, 0.0, 0.0, 0.05, 3.0] for x in np.linspace(-5, 5, 12)]
    boxes += [[0.0, y, 0.0, 6.0, 0.05] for y in (-1.0, 1.0)]
    obs = build_obstacles(np.array([boxes]))
    n = obs.count[0]
    assert n > 4 * len(boxes)
    assert sorted(obs.tree_edge[0, :n].tolist()) == list(range(n))
    # next/prev form consistent cycles.
    nxt, prv = obs.next[0, :n], obs.prev[0, :n]
    np.testing.assert_array_equal(prv[nxt], np.arange(n))


def test_crowd_package_does_not_import_torch():
    code = (
        "import sys, drlth.sim.crowd as c; import numpy as np;"
        "c.build_obstacles(num_envs=1);"
        "assert 'torch' not in sys.modules, 'torch imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("name", sorted(CROWD_MODELS))
def test_out_may_alias_the_velocity_input(name):
    # The world passes out=ped_vel: neighbours must still see the old velocities.
    model = CROWD_MODELS[name]
    rng = np.random.default_rng(1)
    pos = rng.uniform(-1.5, 1.5, (1, 8, 2)).astype(np.float32)
    vel = rng.uniform(-1, 1, (1, 8, 2)).astype(np.float32)
    pref = rng.uniform(-1, 1, (1, 8, 2)).astype(np.float32)
    rest = (np.full((1, 8), 0.3, np.float32), np.full((1, 8), 1.5, np.float32),
            np.ones((1, 8), bool), model.params_cls())  # fmt: skip
    expected = model.velocities(pos, vel, pref, *rest)
    buf = vel.copy()
    got = model.velocities(pos, buf, pref, *rest, out=buf)
    assert got is buf
    np.testing.assert_array_equal(buf, expected)
    f64 = np.zeros((1, 8, 2))
    model.velocities(pos, vel, pref, *rest, out=f64)
    np.testing.assert_allclose(f64, expected)


def _reference_box_polygons(static_box):
    # box_polygons as a loop over boxes with numpy scalars (the code the vectorised one replaced)
    local = np.array([[1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0]])
    out = []
    for env in np.asarray(static_box, dtype=np.float64):
        polys = []
        for cx, cy, yaw, hl, hw in env:
            if hl <= 0.0 or hw <= 0.0:
                continue
            c, s = np.cos(yaw), np.sin(yaw)
            lx, ly = local[:, 0] * hl, local[:, 1] * hw
            xy = np.stack([cx + c * lx - s * ly, cy + s * lx + c * ly], axis=1)
            polys.append(xy.astype(np.float32))
        out.append(polys)
    return out


def _random_boxes(rng, n_env, n_box):
    boxes = np.c_[
        rng.uniform(-200, 200, (n_env * n_box, 2)),
        rng.uniform(-7, 7, n_env * n_box),
        rng.uniform(0.1, 3, (n_env * n_box, 2)),
    ].reshape(n_env, n_box, 5)
    boxes[rng.random((n_env, n_box)) < 0.3, 3 + rng.integers(0, 2)] = 0.0  # unused slots
    return boxes.astype(np.float32 if rng.random() < 0.5 else np.float64)


def test_box_polygons_match_the_per_box_loop_bit_for_bit():
    rng = np.random.default_rng(3)
    for _ in range(50):
        boxes = _random_boxes(rng, int(rng.integers(1, 4)), int(rng.integers(0, 9)))
        got, want = box_polygons(boxes), _reference_box_polygons(boxes)
        assert len(got) == len(want)
        for g, w in zip(got, want):
            assert len(g) == len(w)
            for a, b in zip(g, w):
                assert a.dtype == b.dtype == np.float32 and np.array_equal(a, b)


def test_boxes_only_fast_path_equals_the_general_builder():
    # polygons=[[]] * E forces the general (per-polygon) path on the same input
    rng = np.random.default_rng(4)
    for _ in range(30):
        boxes = _random_boxes(rng, int(rng.integers(1, 4)), int(rng.integers(0, 9)))
        fast = build_obstacles(boxes)
        slow = build_obstacles(boxes, polygons=[[] for _ in range(boxes.shape[0])])
        for name in fast.__dataclass_fields__:
            a, b = getattr(fast, name), getattr(slow, name)
            assert a.dtype == b.dtype and np.array_equal(a, b), name


def test_boxes_only_fast_path_errors_match_the_general_builder():
    # a box too thin for float32 at its position has a zero-length edge
    boxes = np.array(
        [[[1, 1, 0, 1, 1], [0, 0, 0, 0, 0]], [[0, 0, 0, 0, 0], [1e7, 1e7, 0, 1, 1e-9]]]
    )
    with pytest.raises(MapError) as fast:
        build_obstacles(boxes)
    with pytest.raises(MapError) as slow:
        build_obstacles(boxes, polygons=[[], []])
    assert (
        str(fast.value) == str(slow.value) == "obstacle polygon 0 of env 1 has a zero-length edge"
    )
    for bad in (np.zeros((2, 5)), np.full((1, 1, 5), np.nan)):
        with pytest.raises(MapError) as fast:
            build_obstacles(bad)
        with pytest.raises(MapError) as slow:
            build_obstacles(bad, polygons=[[]])
        assert str(fast.value) == str(slow.value)
    with pytest.raises(MapError, match="num_envs=3 but the obstacles cover 2 envs"):
        build_obstacles(boxes[:, :1], num_envs=3)


def test_boxes_only_fast_path_checks_edges_in_float32():
    # edges of 2e-30 m: float32 squares underflow to 0, so the general path calls them
    # zero-length (float64 squares would not)
    boxes = np.array([[[0.0, 0.0, 0.0, 1.0, 1e-30]]])
    with pytest.raises(MapError) as fast:
        build_obstacles(boxes)
    with pytest.raises(MapError) as slow:
        build_obstacles(boxes, polygons=[[]])
    assert (
        str(fast.value) == str(slow.value) == "obstacle polygon 0 of env 0 has a zero-length edge"
    )
    ok = np.array([[[0.0, 0.0, 0.0, 1.0, 1e-15]]])  # squares 4e-30: still > 0 in float32
    for name in ("count", "point"):
        assert np.array_equal(
            getattr(build_obstacles(ok), name), getattr(build_obstacles(ok, polygons=[[]]), name)
        )
