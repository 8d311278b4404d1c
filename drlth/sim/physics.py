"""The physics of one control step of every environment, one kernel call per chunk.

:meth:`World.step <drlth.sim.world.World.step>` used to call one kernel per stage
and sub-step (crowd, pedestrian integration, sensor primitives, traffic, the robot,
then the sensors), each a parallel region of its own or a serial loop. Environments
are independent, so :func:`physics_step` runs the whole sequence of each environment
of a chunk of consecutive environments: ORCA's new velocities (when the crowd model is
ORCA), per sub-step pedestrian integration, primitives, traffic and the robot with its
collision check, then the pedestrians' new goals and the final primitives;
:func:`step_chunk` then renders the sensors of the chunk's environments in a second kernel.
:func:`run_chunks` runs the chunks side by side, one per thread (both kernels release the
GIL), with one fork and join per step and no serial stage between them. Each stage is a
per-env function (``integrate_env``, ``traffic_env``, ``orca_env``, ...; the batched
``traffic_step``, ``orca_velocities`` and ``SensorRig.observe`` loop over the same ones),
so it computes exactly what running the stages one after the other over all envs computes
(``tests/sim/world/test_physics_fused.py``, for 1, 2, 3, 7 and 64 chunks).

The kernel is serial, and the threads are Python's, because Numba's ``prange`` made the
step the largest compile of a first run: its parallel loop's gufunc and its caller each
link and generate code for every callee again (docs/ARCHITECTURE.md, "Compile time on a
cold cache").
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor

from numba import njit

from drlth.sim.crowd.orca import orca_env
from drlth.sim.kernels import goals_env, integrate_env, pack_primitives, robot_env
from drlth.sim.sensors.rig import observe_batch
from drlth.sim.traffic.kernels import (
    Obstacles,
    TrafficParams,
    TrafficScratch,
    traffic_env,
    traffic_scratch,
)


@njit(cache=True, nogil=True)
def physics_step(world, crowd, lo, hi):
    """Advance environments ``lo`` to ``hi - 1`` by ``params.n_sub`` physics sub-steps of
    ``params.sub_dt`` seconds (:func:`run_chunks` calls it for each chunk of envs, on
    its own thread; it releases the GIL).

    :param world: :class:`~drlth.sim.state.PhysicsArgs` (``World._physics_groups``), the
        groups

        - ``robot``: :class:`~drlth.sim.state.Robot`, the pose in/out;
        - ``peds``: :class:`~drlth.sim.state.Pedestrians`, in/out;
        - ``veh``: :class:`~drlth.sim.state.Vehicles` and ``cyc``
          :class:`~drlth.sim.state.Cyclists`, in/out;
        - ``lanes``: :class:`~drlth.sim.state.LaneArrays` (``LaneGraph.arrays()``);
        - ``scene``: :class:`~drlth.sim.state.Scene`: static obstacles and grids
          (``walkable`` holds the walk levels);
        - ``params``: :class:`~drlth.sim.state.StepParams`;
        - ``buf``: :class:`~drlth.sim.state.StepBuffers`: the sensor primitives, rewritten
          after every sub-step and at the end, the traffic's scratch boxes, and the step's
          first collision class and smallest pedestrian distance, in/out.
    :param crowd: ``None`` (the pedestrians' velocities are already set), or first set
        them with ORCA, as :func:`~drlth.sim.crowd.orca.orca_velocities` would: an
        :class:`~drlth.sim.crowd.orca.OrcaStep` over ``peds``' arrays.
    :param lo: the first env of the chunk; ``hi``: one past its last.
    """
    robot, peds, veh, cyc, lanes, scene, params, buf = world
    # the fields the step itself reads, as locals (the stage functions take the groups)
    pose, v_cmd = robot.pose, robot.v_cmd
    hl, hw, rh = robot.half_length, robot.half_width, robot.height
    ped_vel, blocked = peds.vel, peds.blocked
    n_sub, sub_dt = params.n_sub, params.sub_dt
    env_seed, vp, cp = params.env_seed, params.vp, params.cp
    discs, boxes, traffic_boxes, traffic_box_vel = buf[:4]  # (robot_env takes buf)
    mp = peds.active.shape[1]
    mv = veh.pos.shape[1]
    ms = scene.static_active.shape[1]
    ped_discs = discs[:, :mp]
    path, cand, src, near, blk, dec = traffic_scratch(
        hi - lo, mv, cyc.pos.shape[1], traffic_boxes.shape[1], mp, vp, cp
    )
    # The physics of the chunk's envs (step_chunk then renders their sensors: rendering
    # the envs one after the other keeps the sensor tables in cache; interleaving physics
    # and sensors per env was 5 % slower on one thread).
    obst = Obstacles(traffic_boxes, traffic_box_vel, ped_discs, ped_vel)
    tpar = TrafficParams(sub_dt, vp, cp)
    for e in range(lo, hi):
        k = e - lo
        scr = TrafficScratch(path[k], cand[k], src[k], near[k], blk[k], dec[k])
        if crowd is not None:
            # every agent sees its neighbours' old velocities: into out, then copied
            orca_env(e, crowd)
            c_vel, c_out = crowd.vel, crowd.out
            for i in range(c_vel.shape[1]):
                c_vel[e, i, 0] = c_out[e, i, 0]
                c_vel[e, i, 1] = c_out[e, i, 1]
        for i in range(mp):
            blocked[e, i] = False
        for _ in range(n_sub):
            integrate_env(e, peds, scene, sub_dt)
            pack_primitives(peds, veh, cyc, scene, params, discs, boxes, e, e + 1)
            traffic_boxes[e, 0, 0] = pose[e, 0]
            traffic_boxes[e, 0, 1] = pose[e, 1]
            traffic_boxes[e, 0, 2] = pose[e, 2]
            traffic_boxes[e, 0, 3] = hl
            traffic_boxes[e, 0, 4] = hw
            traffic_boxes[e, 0, 5] = rh
            traffic_box_vel[e, 0, 0] = v_cmd[e] * math.cos(pose[e, 2])
            traffic_box_vel[e, 0, 1] = v_cmd[e] * math.sin(pose[e, 2])
            for j in range(ms):
                for k in range(6):
                    traffic_boxes[e, 1 + j, k] = boxes[e, mv + j, k]
            traffic_env(e, lanes, env_seed, veh, cyc, obst, tpar, scr)
            robot_env(e, robot, peds, veh, cyc, scene, sub_dt, buf)
        goals_env(e, peds, scene, params)
        pack_primitives(peds, veh, cyc, scene, params, discs, boxes, e, e + 1)


def step_chunk(world, crowd, sensor, lo, hi) -> None:
    """One chunk of :func:`run_chunks`: :func:`physics_step` on envs ``lo`` to ``hi - 1``,
    then, when ``sensor`` is not ``None``, their sensors at the end of the step
    (:func:`~drlth.sim.sensors.rig.observe_batch` with ``sensor``, a
    :class:`~drlth.sim.sensors.rig.SensorArgs` from ``SensorRig.kernel_args``). Both
    kernels release the GIL.

    Two kernels and not one: called from the step kernel, the sensors' code was linked,
    optimised and compiled to machine code once more inside it, on top of its compilation
    for the first frame's ``observe_batch`` (docs/ARCHITECTURE.md, "Compile time on a cold
    cache").
    """
    physics_step(world, crowd, lo, hi)
    if sensor is not None:
        buf = world.buf
        observe_batch(world.robot.pose, buf.discs, buf.boxes, sensor, lo, hi)


class _Pool:
    """The process's worker threads of :func:`run_chunks`, made on first use and again
    after a fork (a forked child has none of its parent's threads)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pool: ThreadPoolExecutor | None = None
        self._size = 0
        self._pid = 0

    def get(self, n: int) -> ThreadPoolExecutor:
        with self._lock:
            if self._pool is None or self._size < n or self._pid != os.getpid():
                old = self._pool if self._pid == os.getpid() else None
                self._pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="drlth-step")
                self._size, self._pid = n, os.getpid()
                if old is not None:
                    old.shutdown(wait=False)
            return self._pool


_POOL = _Pool()


def run_chunks(args: tuple, n_env: int, n_threads: int) -> None:
    """Run :func:`step_chunk` (``args``: its arguments before ``lo``, ``hi``) over
    ``n_threads`` chunks of consecutive envs (clamped to 1..``n_env``): the first on the
    calling thread, each other on a worker thread. The kernel releases the GIL, so the
    chunks run side by side; every chunk has finished when this returns, and the first
    exception raised by any chunk is raised again here (why threads and not ``prange``:
    the module docstring).
    """
    n = max(1, min(int(n_threads), n_env))
    if n == 1:
        step_chunk(*args, 0, n_env)
        return
    pool = _POOL.get(n - 1)
    futures = [
        pool.submit(step_chunk, *args, c * n_env // n, (c + 1) * n_env // n) for c in range(1, n)
    ]
    error: BaseException | None = None
    try:
        step_chunk(*args, 0, n_env // n)
    except BaseException as ex:  # wait for the other chunks before raising
        error = ex
    for f in futures:
        try:
            f.result()
        except BaseException as ex:
            error = error or ex
    if error is not None:
        raise error
