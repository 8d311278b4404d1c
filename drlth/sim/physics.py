"""The physics of one control step of every environment, in one parallel region.

:meth:`World.step <drlth.sim.world.World.step>` used to call one kernel per stage
and sub-step (crowd, pedestrian integration, sensor primitives, traffic, the robot,
then the sensors), each a parallel region of its own or a serial loop. Environments
are independent, so :func:`physics_step` runs the whole sequence of one environment
inside a single ``prange`` over chunks of consecutive environments (one chunk per
Numba thread): ORCA's new velocities (when the crowd model is ORCA), per sub-step
pedestrian integration, primitives, traffic and the robot with its collision check,
then the pedestrians' new goals and the final primitives; then the sensors of the
chunk's environments. Each stage is a per-env function (``integrate_env``,
``traffic_env``, ``orca_env``, ``observe_env``, ...; the batched ``traffic_step``,
``orca_velocities`` and ``SensorRig.observe`` loop over the same ones), so it computes
exactly what running the stages one after the other over all envs computes
(``tests/sim/world/test_physics_fused.py``), with one fork and join per step instead
of about eight and no serial stage between them.
"""

from __future__ import annotations

import math

from numba import njit, prange

from drlth.sim.crowd.orca import orca_env
from drlth.sim.kernels import goals_env, integrate_env, pack_env, robot_env
from drlth.sim.sensors.rig import observe_env
from drlth.sim.traffic.kernels import traffic_env, traffic_scratch


@njit(cache=True, parallel=True)
def physics_step(
    crowd,
    n_sub,
    sub_dt,
    pose,
    v_cmd,
    w_cmd,
    robot_box,
    ped,
    ped_height,
    goal_seed,
    goal_reach,
    walk_mode,
    cross_factor,
    static_box,
    static_height,
    static_active,
    walkable,
    drivable,
    ox,
    oy,
    res,
    graph,
    veh,
    cyc,
    env_seed,
    veh_height,
    cyc_height,
    vp,
    cp,
    discs,
    boxes,
    traffic_boxes,
    traffic_box_vel,
    collision,
    min_ped,
    sensor,
    n_threads,
):
    """Advance every environment by ``n_sub`` physics sub-steps of ``sub_dt`` seconds.

    :param crowd: ``None`` (the pedestrians' velocities are already set), or first set
        them with ORCA, as :func:`~drlth.sim.crowd.orca.orca_velocities` would: (pref,
        max_speed, ext_pos, ext_vel, ext_radius, ext_active, ignore_robot, the eleven
        obstacle arrays, neighbor_dist, max_neighbors, time_horizon, time_horizon_obst,
        dt, out scratch [E, Mp, 2], ``orca_scratch(E, ...)``...).

    :param pose: float64 [E, 3] robot pose, in/out; ``v_cmd``, ``w_cmd`` float64 [E].
    :param robot_box: (half length, half width, height) of the robot [m].
    :param ped: (pos, vel, radius, active, blocked, goal, home, wander, standing,
        goal_count, level) arrays of the pedestrians [E, Mp, ...], in/out.
    :param goal_seed: uint64 [E] seeds of the pedestrian goal draws.
    :param walk_mode: 0 road crowd, 1 CARLA-like sidewalk walkers
        (:mod:`drlth.sim.walkers`); ``cross_factor`` the share of legs that cross
        the road between crossings. ``walkable`` holds the walk levels.
    :param graph: the eight lane-graph arrays (``LaneGraph.arrays()``).
    :param veh: (lane, s, nchg, pos, yaw, speed, length, width, vdes, active) [E, Mv, ...].
    :param cyc: (lane, s, nchg, d, pos, yaw, speed, vdes, radius, active) [E, Mc, ...].
    :param discs: float32 [E, Mp + Mc, 4] and ``boxes`` float32 [E, Mv + Ms, 6]: the sensor
        primitives, rewritten after every sub-step and at the end.
    :param traffic_boxes: float32 [E, 1 + Ms, 6] scratch (what the traffic sees besides
        itself: the robot box, then the static boxes) with velocities ``traffic_box_vel``.
    :param collision: int8 [E] first collision class of the step, in/out;
        ``min_ped`` float64 [E] smallest pedestrian distance, in/out.
    :param sensor: ``None``, or render every env's sensors at the end of the step, as
        :func:`~drlth.sim.sensors.rig.observe_batch` would: (weather, seed, step,
        ``SensorRig.kernel_tables(E)``..., fpv, bev, ranges).
    :param n_threads: Numba threads of the caller (``numba.get_num_threads()``): the envs
        are split into that many chunks of consecutive envs, one per thread.
    """
    hl, hw, rh = robot_box
    ped_pos, ped_vel, ped_radius, ped_active, blocked = ped[:5]
    goal, home, wander, standing, count, level = ped[5:]
    lane_offsets, lane_xy, lane_s, lane_yaw, lane_width, lane_length, succ_offsets, succ = graph
    v_lane, v_s, v_nchg, v_pos, v_yaw, v_speed, v_length, v_width, v_vdes, v_active = veh
    c_lane, c_s, c_nchg, c_d, c_pos, c_yaw, c_speed, c_vdes, c_radius, c_active = cyc
    n_env, mp = ped_active.shape
    mv = v_pos.shape[1]
    ms = static_active.shape[1]
    ped_discs = discs[:, :mp]
    path, cand, src, near, blk, dec = traffic_scratch(
        n_env, mv, c_pos.shape[1], traffic_boxes.shape[1], mp, vp, cp
    )
    # One chunk of consecutive envs per thread: the physics of the chunk's envs, then
    # their sensors (rendering the envs one after the other keeps the sensor tables in
    # cache; interleaving physics and sensors per env was 5 % slower on one thread).
    n_chunks = max(1, min(n_threads, n_env))
    for c in prange(n_chunks):
        lo = c * n_env // n_chunks
        hi = (c + 1) * n_env // n_chunks
        for e in range(lo, hi):
            if crowd is not None:
                (pref, max_speed, ext_pos, ext_vel, ext_radius, ext_active, ignore,
                 o_pt, o_dir, o_next, o_prev, o_convex, o_count, t_edge, t_left, t_right,
                 nd, mn, th, tho, dt, out, lines, nbi, nbd, onb, onb_d, stack) = crowd  # fmt: skip
                # every agent sees its neighbours' old velocities: into out, then copied
                orca_env(
                    e, ped_pos, ped_vel, pref, ped_radius, max_speed, ped_active,
                    ext_pos, ext_vel, ext_radius, ext_active, ignore,
                    o_pt, o_dir, o_next, o_prev, o_convex, o_count, t_edge, t_left, t_right,
                    nd, mn, th, tho, dt, out,
                    lines[e], nbi[e], nbd[e], onb[e], onb_d[e], stack[e],
                )  # fmt: skip
                for i in range(mp):
                    ped_vel[e, i, 0] = out[e, i, 0]
                    ped_vel[e, i, 1] = out[e, i, 1]
            for i in range(mp):
                blocked[e, i] = False
            for _ in range(n_sub):
                integrate_env(
                    e, ped_pos, ped_vel, ped_radius, ped_active, blocked, static_box,
                    static_active, walkable, ox, oy, res, sub_dt, level,
                )  # fmt: skip
                pack_env(
                    e, ped_pos, ped_radius, ped_active, ped_height,
                    c_pos, c_radius, c_active, cyc_height,
                    v_pos, v_yaw, v_length, v_width, v_active, veh_height,
                    static_box, static_height, static_active, discs, boxes,
                )  # fmt: skip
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
                traffic_env(
                    e, lane_offsets, lane_xy, lane_s, lane_yaw, lane_width, lane_length,
                    succ_offsets, succ, env_seed, sub_dt,
                    v_lane, v_s, v_nchg, v_pos, v_yaw, v_speed, v_length, v_width, v_vdes, v_active,
                    c_lane, c_s, c_nchg, c_d, c_pos, c_yaw, c_speed, c_vdes, c_radius, c_active,
                    traffic_boxes, traffic_box_vel, ped_discs, ped_vel, vp, cp,
                    path[e], cand[e], src[e], near[e], blk[e], dec[e],
                )  # fmt: skip
                robot_env(
                    e, pose, v_cmd, w_cmd, sub_dt, hl, hw,
                    ped_pos, ped_radius, ped_active, c_pos, c_radius, c_active,
                    v_pos, v_yaw, v_length, v_width, v_active, static_box, static_active,
                    drivable, ox, oy, res, collision, min_ped,
                )  # fmt: skip
            goals_env(
                e, ped_pos, goal, home, wander, ped_active, standing, blocked, count, goal_seed,
                walkable, ox, oy, res, goal_reach, level, walk_mode, cross_factor, ped_radius,
            )  # fmt: skip
            pack_env(
                e, ped_pos, ped_radius, ped_active, ped_height,
                c_pos, c_radius, c_active, cyc_height,
                v_pos, v_yaw, v_length, v_width, v_active, veh_height,
                static_box, static_height, static_active, discs, boxes,
            )  # fmt: skip
        if sensor is not None:
            for e in range(lo, hi):
                observe_env(e, pose, discs, boxes, *sensor)
