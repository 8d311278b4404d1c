"""The fused step (drlth.sim.physics.physics_step) equals the stage-by-stage kernels.

The reference is the sequence World.step ran before the stages were fused: per
sub-step the pedestrian integration of every env, the sensor primitives, the traffic
(through the public ``step_traffic``) and the robot of every env, then the pedestrians'
goals and the primitives, then ``SensorRig.observe``. Both start from the same mid-episode state
and must agree bit for bit, for every chunking of the envs over threads.
"""

import copy

import numpy as np
import pytest

from drlth.envs import make_vec
from drlth.sim.crowd.orca import orca_velocities
from drlth.sim.kernels import goals_env, integrate_env, robot_env
from drlth.sim.physics import run_chunks
from drlth.sim.traffic.state import step_traffic

STATE = (
    "robot_pose", "ped_pos", "ped_vel", "ped_pref", "ped_goal", "ped_goal_count", "ped_blocked",
    "discs", "boxes",
)  # fmt: skip


def _reference_step(w, v_cmd, w_cmd):
    """World.step's physics as separate stages (the code the fused kernel replaced)."""
    # the crowd through the public batched ORCA call (a wrapper: not fused by World)
    w.crowd_velocities = lambda *a, **k: orca_velocities(*a, **k)
    assert w._crowd() is None
    cfg = w.config
    tr = w.traffic
    E = w.num_envs
    hl, hw = 0.5 * cfg.robot_length, 0.5 * cfg.robot_width
    collision = np.zeros(E, np.int8)
    min_ped = np.full(E, np.inf)
    # the groups of the world's arrays, as the stage functions take them (views: in place)
    robot, peds, veh, cyc, _, scene, params, buf = w._physics_groups(
        v_cmd, w_cmd, collision, min_ped
    )
    rb, rv = w._traffic_boxes[:, :1], w._traffic_box_vel[:, :1]
    Mp = w.ped_pos.shape[1]
    Mv = tr.veh_pos.shape[1]
    w.ped_blocked[:] = False
    for _ in range(w.n_sub):
        for e in range(E):
            integrate_env(e, peds, scene, w.sub_dt)
        w._pack_primitives()
        rb[:, 0, 0:3] = w.robot_pose
        rb[:, 0, 3] = hl
        rb[:, 0, 4] = hw
        rb[:, 0, 5] = cfg.robot_height
        rv[:, 0, 0] = v_cmd * np.cos(w.robot_pose[:, 2])
        rv[:, 0, 1] = v_cmd * np.sin(w.robot_pose[:, 2])
        w._traffic_boxes[:, 1:] = w.boxes[:, Mv:]
        step_traffic(
            w.graph, tr, w.sub_dt, boxes=w._traffic_boxes, discs=w.discs[:, :Mp],
            box_vel=w._traffic_box_vel, disc_vel=w.ped_vel,
            vehicle_params=w._vehicle_params, cyclist_params=w._cyclist_params,
        )  # fmt: skip
        for e in range(E):
            robot_env(e, robot, peds, veh, cyc, scene, w.sub_dt, buf)
    for e in range(E):
        goals_env(e, peds, scene, params)
    w._pack_primitives()
    w.steps += 1
    out = w.sensors.allocate(E)
    w.sense(*out)
    return collision, min_ped, out


def _fused_step(w, v_cmd, w_cmd, n_threads):
    E = w.num_envs
    collision = np.zeros(E, np.int8)
    min_ped = np.full(E, np.inf)
    w.steps += 1
    out = w.sensors.allocate(E)
    sensor = w.sensors.kernel_args(w.weather, w.seed, w.steps, out)
    crowd = w._crowd()
    assert crowd is not None  # ORCA: computed inside the fused region
    run_chunks((w._physics_groups(v_cmd, w_cmd, collision, min_ped), crowd, sensor), E, n_threads)
    return collision, min_ped, out


@pytest.mark.parametrize(
    "env_id, kw",
    [
        ("DRLTH/Town02-Task2-v0", {"weather": "random"}),
        ("DRLTH/Town03-Task2-v0", {}),
        ("DRLTH/Town02-Task2Crowded-v0", {}),  # the road crowd
        ("DRLTH/Town01-Task2-v0", {"scenario": {"cross_factor": 0.5}}),
        ("DRLTH/Density-0.3-v0", {}),  # no traffic at all: empty vehicle arrays
    ],
)
def test_fused_step_equals_the_stage_by_stage_kernels(env_id, kw):
    E = 7
    env = make_vec(env_id, E, history=1, **kw)
    env.reset(seed=11)
    rng = np.random.default_rng(5)
    for _ in range(25):  # a mid-episode state: moving traffic, new goals, some collisions
        env.step(rng.uniform([0.0, -1.0], [2.0, 1.0], size=(E, 2)))
    base = env.core.world
    acts = rng.uniform([0.0, -1.0], [2.0, 1.0], size=(4, E, 2))
    ref = copy.deepcopy(base)
    ref_out = [_reference_step(ref, a[:, 0].copy(), a[:, 1].copy()) for a in acts]
    for n_threads in (1, 2, 3, E, 64):  # chunks of envs; more chunks than envs are clamped
        w = copy.deepcopy(base)
        for a, (c_ref, m_ref, s_ref) in zip(acts, ref_out):
            c, m, s = _fused_step(w, a[:, 0].copy(), a[:, 1].copy(), n_threads)
            np.testing.assert_array_equal(c, c_ref)
            np.testing.assert_array_equal(m, m_ref)
            for x, y in zip(s, s_ref):
                np.testing.assert_array_equal(x, y)
        for name in STATE:
            np.testing.assert_array_equal(getattr(w, name), getattr(ref, name), err_msg=name)
        for name in type(w.traffic).__dataclass_fields__:
            np.testing.assert_array_equal(
                getattr(w.traffic, name), getattr(ref.traffic, name), err_msg=name
            )
    # the steps really moved things (a kernel that did nothing would fail above, but
    # only where the reference moved)
    assert not np.array_equal(ref.robot_pose, base.robot_pose)
    if base.traffic.veh_pos.size:
        assert not np.array_equal(ref.traffic.veh_pos, base.traffic.veh_pos)
    assert ref_out[-1][2][1].any() and ref_out[-1][2][0].any()  # BEV and FPV drawn
    assert np.isfinite(np.concatenate([m for _, m, _ in ref_out])).any()  # pedestrians near


def test_world_step_senses_like_a_separate_sense_call():
    E = 5
    a = make_vec("DRLTH/Town01-Task2-v0", E, history=1, weather="random")
    b = make_vec("DRLTH/Town01-Task2-v0", E, history=1, weather="random")
    a.reset(seed=2)
    b.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(5):
        act = rng.uniform([0.0, -1.0], [2.0, 1.0], size=(E, 2))
        wa, wb = a.core.world, b.core.world
        fused = wa.sensors.allocate(E)
        wa.step(act.astype(np.float64), sense_into=fused)
        wb.step(act.astype(np.float64))
        sep = wb.sensors.allocate(E)
        wb.sense(*sep)
        for x, y in zip(fused, sep):
            np.testing.assert_array_equal(x, y)


class _Recorder:
    """Stands in for the kernel: records each chunk's (lo, hi) and thread, and raises
    for the chunk that starts at ``fail``."""

    def __init__(self, fail=None, delay=0.0):
        import threading

        self.calls, self.fail, self.delay, self.lock = [], fail, delay, threading.Lock()

    def __call__(self, *args):
        import threading
        import time

        lo, hi = args[-2:]
        time.sleep(self.delay)
        with self.lock:
            self.calls.append((lo, hi, threading.get_ident()))
        if lo == self.fail:
            raise ZeroDivisionError(f"chunk {lo}")


@pytest.mark.parametrize("n_env, n_threads", [(7, 1), (7, 2), (7, 3), (2, 8), (64, 4)])
def test_run_chunks_covers_every_env_once_on_several_threads(monkeypatch, n_env, n_threads):
    import threading

    from drlth.sim import physics

    rec = _Recorder(delay=0.01)
    monkeypatch.setattr(physics, "step_chunk", rec)
    run_chunks(("a", "b"), n_env, n_threads)
    n = min(n_threads, n_env)
    spans = sorted((lo, hi) for lo, hi, _ in rec.calls)
    assert len(spans) == n
    assert spans[0][0] == 0 and spans[-1][1] == n_env
    assert all(a[1] == b[0] for a, b in zip(spans, spans[1:]))  # no gap, no overlap
    threads = {t for _, _, t in rec.calls}
    assert len(threads) == n and threading.get_ident() in threads


def test_run_chunks_raises_a_chunks_error_after_every_chunk_finished(monkeypatch):
    from drlth.sim import physics

    rec = _Recorder(fail=3, delay=0.05)  # the second of three chunks of 9 envs
    monkeypatch.setattr(physics, "step_chunk", rec)
    with pytest.raises(ZeroDivisionError, match="chunk 3"):
        run_chunks((), 9, 3)
    assert sorted(lo for lo, _, _ in rec.calls) == [0, 3, 6]


def _child(q):

    from drlth.sim import physics

    rec = _Recorder()
    physics.step_chunk = rec
    physics.run_chunks((), 6, 2)
    q.put(sorted((int(lo), int(hi)) for lo, hi, _ in rec.calls))


def test_run_chunks_works_in_a_forked_child_of_a_process_that_used_it(monkeypatch):
    """A forked child inherits the parent's pool object but none of its threads: the
    pool is made again there (a stale one would hang the child's first step)."""
    import multiprocessing as mp

    from drlth.sim import physics

    monkeypatch.setattr(physics, "step_chunk", _Recorder())
    run_chunks((), 6, 2)  # the parent's pool exists
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(q,))
    p.start()
    p.join(30)
    alive = p.is_alive()
    if alive:
        p.kill()
    assert not alive, "the forked child hung in run_chunks"
    assert p.exitcode == 0
    assert q.get(timeout=5)[:2] == [(0, 3), (3, 6)]
