"""Numba kernels of one physics sub-step of vehicles and cyclists, batched over E envs.

Vehicles (kinematic bicycle, rear-axle reference, wheelbase ``L``):

.. math::
    \\dot x_r = v\\cos\\psi,\\quad \\dot y_r = v\\sin\\psi,\\quad
    \\dot\\psi = \\frac{v}{L}\\tan\\delta

integrated exactly over a step (an arc at constant v, delta); the state
position is the box centre, ``L / 2`` ahead of the rear axle. The steering
angle comes from pure pursuit of a point on the lane centre,
``delta = atan(2 L sin(alpha) / l_d)``. The speed follows the IDM
(Treiber et al. 2000) behind the most constraining obstacle in the corridor
along the path:

.. math::
    \\dot v = a\\Big[1 - (v / v_0)^\\delta - \\big(s^*(v, \\Delta v) / s\\big)^2\\Big],\\quad
    s^* = s_0 + \\max\\big(0, vT + \\frac{v \\Delta v}{2\\sqrt{ab}}\\big)

with the net gap ``s`` (see ``params.py``). Speeds are never negative; an
emergency clamp keeps a step from closing any gap below ``hard_margin``.

Cyclists ride the lane centre line at a lateral offset ``d`` (left positive)
near the right edge, with the same IDM form (their own constants) and a
bounded side-step away from a slow obstacle ahead.

Decisions of a sub-step are taken for all agents from the state at its start
(Jacobi update), then all agents move.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.sim.geometry import disc_box_distance
from drlth.sim.traffic.lanes import (
    CLASS_CYCLIST,
    CLASS_VEHICLE,
    PathStart,
    choose_successor,
    lane_pose_at,
    point_index,
    project_on_lane,
    sample_path,
)
from drlth.sim.traffic.params import (
    C_ACCEL,
    C_AVOID_DISTANCE,
    C_CORRIDOR_MARGIN,
    C_DECEL,
    C_DELTA,
    C_EDGE_MARGIN,
    C_HARD_MARGIN,
    C_HEADWAY,
    C_LATERAL_RATE,
    C_LOOKAHEAD,
    C_MAX_BRAKE,
    C_MAX_SHIFT,
    C_MIN_GAP,
    C_SAMPLE_STEP,
    V_ACCEL,
    V_CORRIDOR_MARGIN,
    V_DECEL,
    V_DELTA,
    V_HARD_MARGIN,
    V_HEADWAY,
    V_LOOKAHEAD,
    V_MAX_BRAKE,
    V_MAX_STEER,
    V_MIN_GAP,
    V_PURSUIT_GAIN,
    V_PURSUIT_MIN,
    V_SAMPLE_STEP,
    V_WHEELBASE_RATIO,
)

# Corridor.alongside: numpy booleans, not literals (a literal would compile the
# candidate search once for the vehicles and once for the cyclists)
_AHEAD = np.bool_(False)
_ALONGSIDE = np.bool_(True)


class IdmCoefs(NamedTuple):
    """The IDM's constants of one agent class (float64; ``params.py``)."""

    a: float  #: maximum acceleration [m/s^2]
    b: float  #: comfortable deceleration [m/s^2]
    s0: float  #: minimum gap [m]
    headway: float  #: time headway T [s]
    delta: float  #: acceleration exponent


@njit(cache=True)
def idm_accel(v, v0, gap, v_lead, idm):
    """IDM acceleration [m/s^2] for speed v behind a leader at net ``gap`` moving at ``v_lead``,
    with the constants ``idm`` (an :class:`IdmCoefs`).

    ``gap = inf`` gives the free-road term only (``s0`` and ``headway`` unused).
    """
    a, b, s0, headway, delta = idm
    free = 1.0 - (v / max(v0, 1e-3)) ** delta
    if not math.isfinite(gap):
        return a * free
    s_star = s0 + max(0.0, v * headway + v * (v - v_lead) / (2.0 * math.sqrt(a * b)))
    g = max(gap, 1e-2)
    return a * (free - (s_star / g) ** 2)


@njit(cache=True)
def bicycle_step(xr, yr, yaw, v, steer, wheelbase, dt):
    """Exact rear-axle kinematic bicycle over ``dt`` at constant v [m/s] and steer [rad].

    Returns the new (x_rear, y_rear, yaw). Constant steering traces a circle of
    radius ``wheelbase / tan(steer)``.
    """
    w = v * math.tan(steer) / wheelbase  # yaw rate [rad/s]
    dpsi = w * dt
    if abs(dpsi) < 1e-9:
        return xr + v * dt * math.cos(yaw), yr + v * dt * math.sin(yaw), yaw
    rad = v / w
    yaw1 = yaw + dpsi
    x1 = xr + rad * (math.sin(yaw1) - math.sin(yaw))
    y1 = yr - rad * (math.cos(yaw1) - math.cos(yaw))
    return x1, y1, math.atan2(math.sin(yaw1), math.cos(yaw1))


@njit(cache=True)
def _project(px, py, pd, n, ox, oy):
    # (along, lat, tangent cos, tangent sin) of (ox, oy) on the sampled path; along < 0 = behind.
    # The first segment at the least squared distance decides; the scan keeps its choice
    # with selects rather than branches (unpredictable), the outputs are computed once.
    best = math.inf
    kb = -1
    tb = 0.0
    for k in range(n - 1):
        ax = px[k]
        ay = py[k]
        bx = px[k + 1] - ax
        by = py[k + 1] - ay
        ll = bx * bx + by * by
        if ll < 1e-12:
            continue
        t = ((ox - ax) * bx + (oy - ay) * by) / ll
        t = 0.0 if (t < 0.0 and k > 0) else t
        t = 1.0 if (t > 1.0 and k < n - 2) else t
        qx = ax + t * bx
        qy = ay + t * by
        d = (ox - qx) ** 2 + (oy - qy) ** 2
        better = d < best
        best = d if better else best
        kb = k if better else kb
        tb = t if better else tb
    if kb < 0:
        return -1.0, 0.0, 1.0, 0.0
    ax = px[kb]
    ay = py[kb]
    bx = px[kb + 1] - ax
    by = py[kb + 1] - ay
    seg = math.sqrt(bx * bx + by * by)
    ux = bx / seg
    uy = by / seg
    along = pd[kb] + tb * (pd[kb + 1] - pd[kb])
    lat = ux * (oy - ay) - uy * (ox - ax)
    return along, lat, ux, uy


@njit(cache=True)
def _box_extent(oc, os_, hl, hw, tc, ts):
    # half extents of a box (heading cos oc, sin os_) along / across a path tangent (tc, ts)
    c = abs(oc * tc + os_ * ts)
    s = abs(-oc * ts + os_ * tc)
    return hl * c + hw * s, hl * s + hw * c


class Corridor(NamedTuple):
    """Whose corridor :func:`_collect` searches, and how wide."""

    ego_cls: int  #: the ego's class (``CLASS_VEHICLE``, ``CLASS_CYCLIST``), not an obstacle
    ego_idx: int  #: int64 the ego's index in its class
    reach: float  #: float64 pre-filter margin around the path samples' bounding box [m]
    lat_keep: float  #: float64 an obstacle counts when its |lat| - extent is below this [m]
    alongside: np.bool_  #: bool also an obstacle whose far end is still ahead


@njit(cache=True)
def _collect(e, corridor, n, veh, cyc, obst, scr):
    """Fill the candidate rows of ``scr.cand`` with every obstacle ahead on the path (the
    first ``n`` samples of ``scr.path``) whose |lat| - extent < lat_keep (``corridor``: a
    :class:`Corridor`).

    Returns the number of candidates. ``reach``: pre-filter margin [m] around the
    bounding box of the path samples. ``scr.src`` gets the vehicle index of a
    vehicle candidate, -1 for any other; ``scr.near`` is scratch.
    "Ahead" means a centre ahead of the ego's (along > 0); with ``alongside`` an
    obstacle whose far end is still ahead (along + extent > 0) counts too.
    ``veh`` / ``cyc``: the traffic groups; ``obst``: :class:`Obstacles`.
    """
    ego_cls, ego_idx, reach, lat_keep, alongside = corridor
    px, py, pd = scr.path[0], scr.path[1], scr.path[2]
    cand = scr.cand
    c_along, c_lat, c_et, c_en, c_v = cand[0], cand[1], cand[2], cand[3], cand[4]
    c_src, near = scr.src, scr.near
    veh_pos, veh_yaw, veh_speed = veh.pos, veh.yaw, veh.speed
    veh_length, veh_width, veh_active = veh.length, veh.width, veh.active
    cyc_pos, cyc_yaw, cyc_speed = cyc.pos, cyc.yaw, cyc.speed
    cyc_radius, cyc_active = cyc.radius, cyc.active
    boxes, box_vel, discs, disc_vel = obst
    m = 0
    x_lo = px[0]
    x_hi = px[0]
    y_lo = py[0]
    y_hi = py[0]
    for k in range(1, n):
        x_lo = min(x_lo, px[k])
        x_hi = max(x_hi, px[k])
        y_lo = min(y_lo, py[k])
        y_hi = max(y_hi, py[k])
    x_lo -= reach
    x_hi += reach
    y_lo -= reach
    y_hi += reach
    # each kind: the obstacles inside the box, listed without a branch per obstacle
    nq = 0
    for j in range(veh_pos.shape[1]):
        ox = veh_pos[e, j, 0]
        oy = veh_pos[e, j, 1]
        out = (not veh_active[e, j]) | ((ego_cls == CLASS_VEHICLE) & (j == ego_idx))
        out = out | (ox < x_lo) | (ox > x_hi) | (oy < y_lo) | (oy > y_hi)
        near[nq] = j
        nq += 0 if out else 1
    for q in range(nq):
        j = near[q]
        ox = veh_pos[e, j, 0]
        oy = veh_pos[e, j, 1]
        along, lat, tc, ts = _project(px, py, pd, n, ox, oy)
        if along <= -8.0:
            continue
        oc = math.cos(veh_yaw[e, j])
        os_ = math.sin(veh_yaw[e, j])
        et, en = _box_extent(oc, os_, 0.5 * veh_length[e, j], 0.5 * veh_width[e, j], tc, ts)
        if along <= (-et if alongside else 0.0) or abs(lat) - en >= lat_keep:
            continue
        c_along[m] = along
        c_lat[m] = lat
        c_et[m] = et
        c_en[m] = en
        c_v[m] = veh_speed[e, j] * (oc * tc + os_ * ts)
        c_src[m] = j
        m += 1
    nq = 0
    for j in range(cyc_pos.shape[1]):
        ox = cyc_pos[e, j, 0]
        oy = cyc_pos[e, j, 1]
        out = (not cyc_active[e, j]) | ((ego_cls == CLASS_CYCLIST) & (j == ego_idx))
        out = out | (ox < x_lo) | (ox > x_hi) | (oy < y_lo) | (oy > y_hi)
        near[nq] = j
        nq += 0 if out else 1
    for q in range(nq):
        j = near[q]
        ox = cyc_pos[e, j, 0]
        oy = cyc_pos[e, j, 1]
        along, lat, tc, ts = _project(px, py, pd, n, ox, oy)
        r = cyc_radius[e, j]
        if along <= (-r if alongside else 0.0) or abs(lat) - r >= lat_keep:
            continue
        c_along[m] = along
        c_lat[m] = lat
        c_et[m] = r
        c_en[m] = r
        c_v[m] = cyc_speed[e, j] * (math.cos(cyc_yaw[e, j]) * tc + math.sin(cyc_yaw[e, j]) * ts)
        c_src[m] = -1
        m += 1
    nq = 0
    for j in range(boxes.shape[1]):
        ox = boxes[e, j, 0]
        oy = boxes[e, j, 1]
        out = (boxes[e, j, 3] <= 0.0) | (ox < x_lo) | (ox > x_hi) | (oy < y_lo) | (oy > y_hi)
        near[nq] = j
        nq += 0 if out else 1
    for q in range(nq):
        j = near[q]
        hl = boxes[e, j, 3]
        ox = boxes[e, j, 0]
        oy = boxes[e, j, 1]
        along, lat, tc, ts = _project(px, py, pd, n, ox, oy)
        if along <= -8.0:
            continue
        et, en = _box_extent(
            math.cos(boxes[e, j, 2]), math.sin(boxes[e, j, 2]), hl, boxes[e, j, 4], tc, ts
        )
        if along <= (-et if alongside else 0.0) or abs(lat) - en >= lat_keep:
            continue
        c_along[m] = along
        c_lat[m] = lat
        c_et[m] = et
        c_en[m] = en
        c_v[m] = box_vel[e, j, 0] * tc + box_vel[e, j, 1] * ts
        c_src[m] = -1
        m += 1
    nd = 0
    for j in range(discs.shape[1]):
        ox = discs[e, j, 0]
        oy = discs[e, j, 1]
        out = (discs[e, j, 2] <= 0.0) | (ox < x_lo) | (ox > x_hi) | (oy < y_lo) | (oy > y_hi)
        near[nd] = j
        nd += 0 if out else 1
    for q in range(nd):
        j = near[q]
        r = discs[e, j, 2]
        ox = discs[e, j, 0]
        oy = discs[e, j, 1]
        along, lat, tc, ts = _project(px, py, pd, n, ox, oy)
        if along <= (-r if alongside else 0.0) or abs(lat) - r >= lat_keep:
            continue
        c_along[m] = along
        c_lat[m] = lat
        c_et[m] = r
        c_en[m] = r
        c_v[m] = disc_vel[e, j, 0] * tc + disc_vel[e, j, 1] * ts
        c_src[m] = -1
        m += 1
    return m


@njit(cache=True)
def _advance_lane(lanes, seed, cls, agent, lane, s, count):
    # move (lane, s, count) past lane ends of the LaneArrays; a dead end clamps s at its end
    lane_length, succ_offsets, succ = lanes.lane_length, lanes.succ_offsets, lanes.succ
    while s > lane_length[lane]:
        nxt = choose_successor(succ_offsets, succ, seed, cls, agent, count, lane)
        if nxt < 0:
            return lane, lane_length[lane], count
        s -= lane_length[lane]
        lane = nxt
        count += 1
    return lane, max(s, 0.0), count


@njit(cache=True)
def traffic_scratch(n_env, mv, mc, mb, md, vp, cp):
    """Scratch of :func:`traffic_env` for ``n_env`` envs of ``mv`` vehicles, ``mc`` cyclists,
    ``mb`` boxes and ``md`` discs: (path, cand, src, near, blk, dec), one row per env."""
    kv = int(vp[V_LOOKAHEAD] / vp[V_SAMPLE_STEP]) + 2
    kc = int(cp[C_LOOKAHEAD] / cp[C_SAMPLE_STEP]) + 2
    kmax = max(kv, kc)
    n_obs = mv + mc + mb + md
    path_all = np.empty((n_env, 3, kmax))
    cand_all = np.empty((n_env, 5, n_obs))
    src_all = np.empty((n_env, n_obs), np.int64)
    near_all = np.empty((n_env, max(mv, mc, mb, md)), np.int64)
    # vehicle-vehicle blocking of an env: along / gap / leader speed, NaN = not blocking
    blk_all = np.empty((n_env, 3, mv, mv))
    dec_all = np.zeros((n_env, 6, max(mv, mc)))
    return path_all, cand_all, src_all, near_all, blk_all, dec_all


class Obstacles(NamedTuple):
    """What the traffic avoids besides its own vehicles and cyclists, in one env batch."""

    boxes: np.ndarray  #: float32 [E, Mb, 6] cx, cy, yaw, hl, hw, h (hl 0: unused)
    box_vel: np.ndarray  #: float32 [E, Mb, 2] world velocities of the boxes [m/s]
    discs: np.ndarray  #: float32 [E, Md, 4] x, y, r, h (r 0: unused)
    disc_vel: np.ndarray  #: float32 [E, Md, 2] world velocities of the discs [m/s]


class TrafficScratch(NamedTuple):
    """One env's scratch of :func:`traffic_env` (a row of each :func:`traffic_scratch`
    array)."""

    path: np.ndarray  #: float64 [3, K] x, y and distance along of the sampled path
    cand: np.ndarray  #: float64 [5, N] along, lat, extents along / across, speed
    src: np.ndarray  #: int64 [N] vehicle index of a candidate, -1 for others
    near: np.ndarray  #: int64 [max(Mv, Mc, Mb, Md)] obstacles inside the path's box
    blk: np.ndarray  #: float64 [3, Mv, Mv] vehicle-vehicle along / gap / speed, NaN: none
    dec: np.ndarray  #: float64 [6, max(Mv, Mc)] decisions: vehicles' acceleration,
    #: steering, smallest gap; cyclists' acceleration, new offset, smallest gap


class TrafficParams(NamedTuple):
    """The sub-step and the parameter vectors of :func:`traffic_env`, read only."""

    dt: float  #: sub-step [s]
    vp: np.ndarray  #: float64 ``VehicleParams.as_array()``
    cp: np.ndarray  #: float64 ``CyclistParams.as_array()``


@njit(cache=True)
def traffic_env(e, lanes, env_seed, veh, cyc, obst, par, scr):
    """Environment ``e``'s part of :func:`traffic_step` (arguments as there; ``obst``:
    :class:`Obstacles`, ``par``: :class:`TrafficParams`), with its :class:`TrafficScratch`.
    Environments are independent.

    The phases, each a function inlined here: every vehicle's decision (pure pursuit, IDM
    behind the obstacles in its corridor), vehicles yielding to each other, every
    cyclist's decision (side-step, IDM), then the vehicles' and the cyclists' motion.
    Decisions all read the state before any motion."""
    dt, vp, cp = par
    scr.dec[:] = 0.0
    seed = env_seed[e]
    _decide_vehicles(e, lanes, seed, veh, cyc, obst, vp, scr)
    _vehicles_yield(e, veh, vp, scr)
    _decide_cyclists(e, lanes, seed, veh, cyc, obst, par, scr)
    _move_vehicles(e, lanes, seed, dt, veh, vp, scr)
    _move_cyclists(e, lanes, seed, dt, cyc, obst.boxes, cp, scr)


@njit(cache=True, inline="always")
def _decide_vehicles(e, lanes, seed, veh, cyc, obst, vp, scr):
    # steering and acceleration of each vehicle; vehicle obstacles into scr.blk
    lane_offsets, lane_xy, lane_s, lane_yaw, lane_width, lane_length, succ_offsets, succ = lanes
    veh_lane, veh_s, veh_nchg, veh_pos, veh_yaw = veh[:5]
    veh_speed, veh_length, veh_width, veh_vdes, veh_active = veh[5:]
    mv = veh_pos.shape[1]
    kv = int(vp[V_LOOKAHEAD] / vp[V_SAMPLE_STEP]) + 2
    a_v = vp[V_ACCEL]
    b_v = vp[V_DECEL]
    idm_free = IdmCoefs(a_v, b_v, 0.0, 0.0, vp[V_DELTA])
    idm = IdmCoefs(a_v, b_v, vp[V_MIN_GAP], vp[V_HEADWAY], vp[V_DELTA])
    px = scr.path[0]
    py = scr.path[1]
    pd = scr.path[2]
    c_along = scr.cand[0]
    c_et = scr.cand[2]
    c_v = scr.cand[4]
    c_src = scr.src
    blk_along = scr.blk[0]
    blk_gap = scr.blk[1]
    blk_v = scr.blk[2]
    acc_v = scr.dec[0]
    steer_v = scr.dec[1]
    gmin_v = scr.dec[2]
    for i in range(mv):
        if not veh_active[e, i]:
            continue
        v = float(veh_speed[e, i])
        hl = 0.5 * veh_length[e, i]
        hw = 0.5 * veh_width[e, i]
        wb = vp[V_WHEELBASE_RATIO] * veh_length[e, i]
        yaw = float(veh_yaw[e, i])
        ex = float(veh_pos[e, i, 0])
        ey = float(veh_pos[e, i, 1])
        start = PathStart(
            seed, CLASS_VEHICLE, i, veh_lane[e, i], float(veh_s[e, i]), veh_nchg[e, i]
        )
        n, dead = sample_path(lanes, start, vp[V_SAMPLE_STEP], kv, scr.path)
        # pure pursuit towards the path point l_d ahead of the rear axle
        ld = max(vp[V_PURSUIT_MIN], vp[V_PURSUIT_GAIN] * v)
        target = max(ld - 0.5 * wb, 0.5)
        tx = px[n - 1]
        ty = py[n - 1]
        for k in range(n - 1):
            if pd[k + 1] >= target:
                seg = pd[k + 1] - pd[k]
                t = (target - pd[k]) / seg if seg > 1e-9 else 1.0
                tx = px[k] + t * (px[k + 1] - px[k])
                ty = py[k] + t * (py[k + 1] - py[k])
                break
        cy_ = math.cos(yaw)
        sy_ = math.sin(yaw)
        rx = ex - 0.5 * wb * cy_
        ry = ey - 0.5 * wb * sy_
        dx = tx - rx
        dy = ty - ry
        dist = math.sqrt(dx * dx + dy * dy)
        steer = 0.0
        if dist > 1e-3:
            alpha = math.atan2(dy, dx) - yaw
            steer = math.atan2(2.0 * wb * math.sin(alpha), dist)
        ms = vp[V_MAX_STEER]
        steer_v[i] = min(max(steer, -ms), ms)
        # IDM behind the most constraining obstacle in the corridor
        corridor = Corridor(
            CLASS_VEHICLE, i, hw + vp[V_CORRIDOR_MARGIN] + 3.5, hw + vp[V_CORRIDOR_MARGIN], _AHEAD
        )
        m = _collect(e, corridor, n, veh, cyc, obst, scr)
        v0 = veh_vdes[e, i]
        acc = idm_accel(v, v0, math.inf, 0.0, idm_free)
        gmin = math.inf
        if math.isfinite(dead):
            gmin = dead - hl
            acc = min(acc, idm_accel(v, v0, gmin, 0.0, idm))
        for j in range(mv):
            blk_along[i, j] = math.nan
        for k in range(m):
            g = c_along[k] - c_et[k] - hl
            if c_src[k] >= 0:  # a vehicle: decided below, once all pairs are known
                blk_along[i, c_src[k]] = c_along[k]
                blk_gap[i, c_src[k]] = g
                blk_v[i, c_src[k]] = c_v[k]
                continue
            acc = min(acc, idm_accel(v, v0, g, c_v[k], idm))
            gmin = min(gmin, g)
        acc_v[i] = acc
        gmin_v[i] = gmin


@njit(cache=True, inline="always")
def _vehicles_yield(e, veh, vp, scr):
    veh_speed, veh_vdes, veh_active = veh.speed, veh.vdes, veh.active
    mv = veh.pos.shape[1]
    idm = IdmCoefs(vp[V_ACCEL], vp[V_DECEL], vp[V_MIN_GAP], vp[V_HEADWAY], vp[V_DELTA])
    blk_along = scr.blk[0]
    blk_gap = scr.blk[1]
    blk_v = scr.blk[2]
    acc_v = scr.dec[0]
    gmin_v = scr.dec[2]
    # vehicles behind vehicles. Two that block each other (a merge, a crossing)
    # would wait forever: the one that sees the other nearer along its path
    # (it is ahead) ignores it, the other yields (ties: lower index goes).
    for i in range(mv):
        if not veh_active[e, i]:
            continue
        v = float(veh_speed[e, i])
        v0 = veh_vdes[e, i]
        acc = acc_v[i]
        for j in range(mv):
            if math.isnan(blk_along[i, j]):
                continue
            if not math.isnan(blk_along[j, i]):
                aij = blk_along[i, j]
                aji = blk_along[j, i]
                if aij < aji or (aij == aji and i < j):
                    continue
            acc = min(acc, idm_accel(v, v0, blk_gap[i, j], blk_v[i, j], idm))
            gmin_v[i] = min(gmin_v[i], blk_gap[i, j])
        acc_v[i] = max(acc, -vp[V_MAX_BRAKE])


@njit(cache=True, inline="always")
def _decide_cyclists(e, lanes, seed, veh, cyc, obst, par, scr):
    # lateral offset and acceleration of each cyclist (par: TrafficParams)
    dt, cp = par.dt, par.cp
    lane_offsets, lane_xy, lane_s, lane_yaw, lane_width, lane_length, succ_offsets, succ = lanes
    cyc_lane, cyc_s, cyc_nchg, cyc_d, cyc_pos = cyc[:5]
    cyc_yaw, cyc_speed, cyc_vdes, cyc_radius, cyc_active = cyc[5:]
    mc = cyc_pos.shape[1]
    kc = int(cp[C_LOOKAHEAD] / cp[C_SAMPLE_STEP]) + 2
    a_c = cp[C_ACCEL]
    b_c = cp[C_DECEL]
    idm_free = IdmCoefs(a_c, b_c, 0.0, 0.0, cp[C_DELTA])
    idm = IdmCoefs(a_c, b_c, cp[C_MIN_GAP], cp[C_HEADWAY], cp[C_DELTA])
    c_along = scr.cand[0]
    c_lat = scr.cand[1]
    c_et = scr.cand[2]
    c_en = scr.cand[3]
    c_v = scr.cand[4]
    acc_c = scr.dec[3]
    dnew_c = scr.dec[4]
    gmin_c = scr.dec[5]
    for i in range(mc):
        if not cyc_active[e, i]:
            continue
        v = float(cyc_speed[e, i])
        r = float(cyc_radius[e, i])
        lane = cyc_lane[e, i]
        s = float(cyc_s[e, i])
        d = float(cyc_d[e, i])
        j = point_index(lane_offsets, lane_s, lane, s)
        cx, cy, _, w = lane_pose_at(lane_xy, lane_s, lane_yaw, lane_width, j, s)
        start = PathStart(seed, CLASS_CYCLIST, i, lane, s, cyc_nchg[e, i])
        n, dead = sample_path(lanes, start, cp[C_SAMPLE_STEP], kc, scr.path)
        margin = cp[C_CORRIDOR_MARGIN]
        d_lim = max(0.5 * w - r - 0.05, 0.0)
        d_base = min(max(-(0.5 * w - cp[C_EDGE_MARGIN]), -d_lim), d_lim)
        corridor = Corridor(
            CLASS_CYCLIST, i, 0.5 * w + r + margin + 3.5, 0.5 * w + r + margin, _ALONGSIDE
        )
        m = _collect(e, corridor, n, veh, cyc, obst, scr)
        # side-step: the nearest slow obstacle blocking the riding line
        v0 = cyc_vdes[e, i]
        d_t = d_base
        best = cp[C_AVOID_DISTANCE]
        kb = -1
        for k in range(m):
            g = c_along[k] - c_et[k] - r
            blocks = abs(c_lat[k] - d_base) < r + c_en[k] + margin
            if blocks and g < best and c_v[k] < 0.5 * v0:
                best = g
                kb = k
        if kb >= 0:
            clear = c_en[kb] + r + margin + 0.05
            d_left = c_lat[kb] + clear
            d_right = c_lat[kb] - clear
            ok_l = abs(d_left - d_base) <= cp[C_MAX_SHIFT] and abs(d_left) <= d_lim
            ok_r = abs(d_right - d_base) <= cp[C_MAX_SHIFT] and abs(d_right) <= d_lim
            if ok_l and (not ok_r or abs(d_left - d_base) <= abs(d_right - d_base)):
                d_t = d_left
            elif ok_r:
                d_t = d_right
        step = cp[C_LATERAL_RATE] * dt
        d1 = d + min(max(d_t - d, -step), step)
        d1 = min(max(d1, -d_lim), d_lim)
        for k in range(m):
            if c_along[k] - c_et[k] - r > 0.0:
                continue
            # alongside: never move sideways into it (stay where we are if already close)
            reach = r + c_en[k] + margin
            if c_lat[k] <= d:
                d1 = max(d1, min(d, c_lat[k] + reach))
            else:
                d1 = min(d1, max(d, c_lat[k] - reach))
        lo = min(d, d1)
        hi = max(d, d1)
        acc = idm_accel(v, v0, math.inf, 0.0, idm_free)
        gmin = math.inf
        if math.isfinite(dead):
            gmin = dead - r
            acc = min(acc, idm_accel(v, v0, gmin, 0.0, idm))
        for k in range(m):
            reach = r + c_en[k] + margin
            g = c_along[k] - c_et[k] - r
            if g <= 0.0 or c_lat[k] + reach <= lo or c_lat[k] - reach >= hi:
                continue
            acc = min(acc, idm_accel(v, v0, g, c_v[k], idm))
            gmin = min(gmin, g)
        acc_c[i] = max(acc, -cp[C_MAX_BRAKE])
        dnew_c[i] = d1
        gmin_c[i] = gmin


@njit(cache=True, inline="always")
def _move_vehicles(e, lanes, seed, dt, veh, vp, scr):
    # the decided motion along the lanes (kinematic bicycle)
    lane_offsets, lane_xy, lane_s, lane_yaw, lane_width, lane_length, succ_offsets, succ = lanes
    veh_lane, veh_s, veh_nchg, veh_pos, veh_yaw = veh[:5]
    veh_speed, veh_length, veh_width, veh_vdes, veh_active = veh[5:]
    mv = veh_pos.shape[1]
    acc_v = scr.dec[0]
    steer_v = scr.dec[1]
    gmin_v = scr.dec[2]
    for i in range(mv):
        if not veh_active[e, i]:
            continue
        v1 = max(0.0, veh_speed[e, i] + acc_v[i] * dt)
        if math.isfinite(gmin_v[i]):
            v1 = min(v1, max(gmin_v[i] - vp[V_HARD_MARGIN], 0.0) / dt)
        wb = vp[V_WHEELBASE_RATIO] * veh_length[e, i]
        yaw = float(veh_yaw[e, i])
        xr = veh_pos[e, i, 0] - 0.5 * wb * math.cos(yaw)
        yr = veh_pos[e, i, 1] - 0.5 * wb * math.sin(yaw)
        xr, yr, yaw = bicycle_step(xr, yr, yaw, v1, steer_v[i], wb, dt)
        x = xr + 0.5 * wb * math.cos(yaw)
        y = yr + 0.5 * wb * math.sin(yaw)
        veh_pos[e, i, 0] = x
        veh_pos[e, i, 1] = y
        veh_yaw[e, i] = yaw
        veh_speed[e, i] = v1
        lane = veh_lane[e, i]
        cnt = veh_nchg[e, i]
        s1 = project_on_lane(lane_offsets, lane_xy, lane_s, lane, x, y, veh_s[e, i] + v1 * dt, 3)
        while s1 > lane_length[lane]:
            nxt = choose_successor(succ_offsets, succ, seed, CLASS_VEHICLE, i, cnt, lane)
            if nxt < 0:
                s1 = lane_length[lane]
                break
            s1 -= lane_length[lane]
            lane = nxt
            cnt += 1
            s1 = project_on_lane(lane_offsets, lane_xy, lane_s, lane, x, y, s1, 3)
        veh_lane[e, i] = lane
        veh_s[e, i] = max(s1, 0.0)
        veh_nchg[e, i] = cnt


@njit(cache=True, inline="always")
def _move_cyclists(e, lanes, seed, dt, cyc, boxes, cp, scr):
    # the decided motion along the lanes, refused into a box
    lane_offsets, lane_xy, lane_s, lane_yaw, lane_width, lane_length, succ_offsets, succ = lanes
    cyc_lane, cyc_s, cyc_nchg, cyc_d, cyc_pos = cyc[:5]
    cyc_yaw, cyc_speed, cyc_vdes, cyc_radius, cyc_active = cyc[5:]
    mc = cyc_pos.shape[1]
    acc_c = scr.dec[3]
    dnew_c = scr.dec[4]
    gmin_c = scr.dec[5]
    for i in range(mc):
        if not cyc_active[e, i]:
            continue
        v1 = max(0.0, cyc_speed[e, i] + acc_c[i] * dt)
        if math.isfinite(gmin_c[i]):
            v1 = min(v1, max(gmin_c[i] - cp[C_HARD_MARGIN], 0.0) / dt)
        lane, s1, cnt = _advance_lane(
            lanes, seed, CLASS_CYCLIST, i, cyc_lane[e, i], cyc_s[e, i] + v1 * dt, cyc_nchg[e, i]
        )
        d0 = float(cyc_d[e, i])
        d1 = dnew_c[i]
        j = point_index(lane_offsets, lane_s, lane, s1)
        x, y, lyaw, _ = lane_pose_at(lane_xy, lane_s, lane_yaw, lane_width, j, s1)
        yaw = lyaw
        if v1 * dt > 1e-4:
            yaw = lyaw + math.atan2(d1 - d0, v1 * dt)
        nx = x - d1 * math.sin(lyaw)
        ny = y + d1 * math.cos(lyaw)
        # never ride into a box (parked car, barrier, the robot): a move that ends
        # inside one, deeper than before, is refused and the cyclist stops
        rc = float(cyc_radius[e, i])
        refused = False
        for jb in range(boxes.shape[1]):
            if boxes[e, jb, 3] <= 0.0:
                continue
            b0, b1, b2 = boxes[e, jb, 0], boxes[e, jb, 1], boxes[e, jb, 2]
            b3, b4 = boxes[e, jb, 3], boxes[e, jb, 4]
            # culling: a box farther than r + hl + hw (+ 1 m) along an axis cannot
            # overlap the disc (dn > 0: the same outcome, no trigonometry)
            reach = rc + b3 + b4 + 1.0
            if abs(nx - b0) > reach or abs(ny - b1) > reach:
                continue
            dn = disc_box_distance(nx, ny, rc, b0, b1, b2, b3, b4)
            if dn < 0.0:
                do = disc_box_distance(cyc_pos[e, i, 0], cyc_pos[e, i, 1], rc, b0, b1, b2, b3, b4)
                if dn < do:
                    refused = True
                    break
        if refused:
            cyc_speed[e, i] = 0.0
            continue
        cyc_pos[e, i, 0] = nx
        cyc_pos[e, i, 1] = ny
        cyc_yaw[e, i] = yaw
        cyc_speed[e, i] = v1
        cyc_lane[e, i] = lane
        cyc_s[e, i] = s1
        cyc_nchg[e, i] = cnt
        cyc_d[e, i] = d1


@njit(cache=True)
def traffic_step(lanes, env_seed, dt, veh, cyc, obst, vp, cp):
    """Advance vehicles and cyclists of E envs by ``dt`` seconds, in place.

    Shapes: vehicles [E, Mv] (``veh.pos`` [E, Mv, 2]); cyclists [E, Mc]
    (``cyc.pos`` [E, Mc, 2]); other obstacles ``obst`` (:class:`Obstacles`): ``boxes``
    [E, Mb, 6] (cx, cy, yaw, hl, hw, h; hl 0 = unused: robot, static obstacles)
    with world velocities ``box_vel`` [E, Mb, 2], ``discs`` [E, Md, 4]
    (x, y, r, h; r 0 = unused: pedestrians) with ``disc_vel`` [E, Md, 2];
    ``env_seed`` [E] uint64 seeds the turn choices; ``vp`` / ``cp`` parameter
    vectors (``VehicleParams.as_array()`` / ``CyclistParams.as_array()``).

    :param lanes: :class:`~drlth.sim.state.LaneArrays` (``LaneGraph.arrays()``).
    :param veh: :class:`~drlth.sim.state.Vehicles`, ``cyc``
        :class:`~drlth.sim.state.Cyclists`: in/out.
    """
    boxes, discs = obst.boxes, obst.discs
    n_env = veh.pos.shape[0]
    path_all, cand_all, src_all, near_all, blk_all, dec_all = traffic_scratch(
        n_env, veh.pos.shape[1], cyc.pos.shape[1], boxes.shape[1], discs.shape[1], vp, cp
    )
    # a serial loop: the world steps the traffic per env inside its step kernel
    # (drlth.sim.physics); this batched form serves direct calls and tests
    par = TrafficParams(dt, vp, cp)
    for e in range(n_env):
        scr = TrafficScratch(
            path_all[e], cand_all[e], src_all[e], near_all[e], blk_all[e], dec_all[e]
        )
        traffic_env(e, lanes, env_seed, veh, cyc, obst, par, scr)
