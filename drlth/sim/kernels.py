"""Numba kernels of the world step that are not crowd, traffic or sensor models.

Robot kinematics and collision, pedestrian integration against static
geometry, pedestrian goal changes, and packing of the world into the disc /
box primitives the sensors and the traffic models see. All batched over E.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.sim.geometry import (
    HIT_CYCLIST,
    HIT_OFFROAD,
    HIT_PEDESTRIAN,
    HIT_STATIC,
    HIT_VEHICLE,
    NO_COLLISION,
    OrientedBox,
    box_box_overlap,
    box_off_grid,
    disc_box_distance,
    disc_walkable,
    point_allowed,
    point_walkable,
)
from drlth.sim.rng import uniform

# Integer constants the kernels pass on are int64 values, not Python ints: Numba compiles a
# callee once per literal argument value (point_walkable, uniform), each a compile of its own.
WALK_PERM_SIDEWALK = np.int64(3)  # drlth.sim.walkers.PERM_SIDEWALK
WALK_PERM_ROAD = np.int64(4)  # drlth.sim.walkers.PERM_ROAD
WALK_MAX_CROSSING_M = 10.0  # longest stretch of road a crossing leg may run over [m]
# the counters of a goal's draws (uniform's last argument)
DRAW_GOAL_RADIUS = np.int64(0)
DRAW_GOAL_ANGLE = np.int64(1)
DRAW_GOAL_CROSS = np.int64(2)


@njit(cache=True)
def unicycle_step(x: float, y: float, yaw: float, v: float, w: float, dt: float):
    """Exact unicycle integration over ``dt`` with constant (v, w). Returns (x, y, yaw)."""
    if abs(w) < 1e-9:
        return x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw
    ny = yaw + w * dt
    r = v / w
    return x + r * (math.sin(ny) - math.sin(yaw)), y - r * (math.cos(ny) - math.cos(yaw)), ny


@njit(cache=True)
def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def robot_collision(e, robot, peds, veh, cyc, scene):
    """Collision class of the robot box of environment ``e`` at its pose and its distance
    to the nearest pedestrian.

    Precedence when several overlap: pedestrian, cyclist, vehicle, static, off-road.
    Returns ``(class_code, min_ped_dist)``; min_ped_dist is inf without pedestrians.

    :param e: the environment.
    :param robot: :class:`~drlth.sim.state.Robot`: the pose and the box's half length and
        width.
    :param peds: :class:`~drlth.sim.state.Pedestrians`, ``veh``
        :class:`~drlth.sim.state.Vehicles` and ``cyc`` :class:`~drlth.sim.state.Cyclists`:
        what the robot may hit.
    :param scene: :class:`~drlth.sim.state.Scene`: the static boxes and the drivable grid.
    """
    pose, hl, hw = robot.pose[e], robot.half_length, robot.half_width
    ped_pos, ped_radius, ped_active = peds.pos[e], peds.radius[e], peds.active[e]
    cyc_pos, cyc_radius, cyc_active = cyc.pos[e], cyc.radius[e], cyc.active[e]
    veh_pos, veh_yaw, veh_active = veh.pos[e], veh.yaw[e], veh.active[e]
    veh_length, veh_width = veh.length[e], veh.width[e]
    static_box, static_active = scene.static_box[e], scene.static_active[e]
    drivable, ox, oy, res = scene.drivable, scene.ox, scene.oy, scene.res
    x, y, yaw = pose[0], pose[1], pose[2]
    footprint = OrientedBox(x, y, yaw, hl, hw)
    hit = NO_COLLISION
    dmin = np.inf
    for i in range(ped_pos.shape[0]):
        if not ped_active[i]:
            continue
        d = disc_box_distance(ped_pos[i, 0], ped_pos[i, 1], ped_radius[i], x, y, yaw, hl, hw)
        if d < dmin:
            dmin = d
        if d < 0.0 and hit == NO_COLLISION:
            hit = HIT_PEDESTRIAN
    if hit != NO_COLLISION:
        return hit, dmin
    for i in range(cyc_pos.shape[0]):
        if cyc_active[i]:
            if (
                disc_box_distance(cyc_pos[i, 0], cyc_pos[i, 1], cyc_radius[i], x, y, yaw, hl, hw)
                < 0
            ):
                return HIT_CYCLIST, dmin
    for i in range(veh_pos.shape[0]):
        if veh_active[i] and box_box_overlap(
            footprint,
            OrientedBox(
                veh_pos[i, 0], veh_pos[i, 1], veh_yaw[i], 0.5 * veh_length[i], 0.5 * veh_width[i]
            ),
        ):
            return HIT_VEHICLE, dmin
    for i in range(static_box.shape[0]):
        if static_active[i] and box_box_overlap(
            footprint,
            OrientedBox(
                static_box[i, 0], static_box[i, 1], static_box[i, 2], static_box[i, 3],
                static_box[i, 4],
            ),
        ):  # fmt: skip
            return HIT_STATIC, dmin
    if box_off_grid(footprint, drivable, ox, oy, res, res):
        return HIT_OFFROAD, dmin
    return NO_COLLISION, dmin


@njit(cache=True)
def integrate_env(e: int, peds, scene, dt: float) -> None:
    """p += v dt for every pedestrian of environment ``e``, refusing moves into static
    geometry.

    A move whose end lies off the pedestrian's walkable area (the cells of walk level
    1..``peds.level``) or inside a static obstacle is refused: the pedestrian stays and
    its velocity is zeroed (``peds.blocked`` set), so no pedestrian ever ends inside
    static geometry or, on the sidewalks, on the road.

    :param e: the environment.
    :param peds: :class:`~drlth.sim.state.Pedestrians`: ``pos`` and ``vel`` in/out,
        ``blocked`` out (the move was refused this sub-step), ``level`` the largest walk
        level each pedestrian may enter.
    :param scene: :class:`~drlth.sim.state.Scene`: the static boxes and the walk levels.
    :param dt: the sub-step [s].
    """
    ped_pos, ped_vel, ped_radius, ped_active, blocked = peds[:5]
    ped_level = peds.level
    static_box, static_active = scene.static_box, scene.static_active
    walkable, ox, oy, res = scene.walkable, scene.ox, scene.oy, scene.res
    M = ped_active.shape[1]
    for i in range(M):
        if not ped_active[e, i]:
            continue
        nx = ped_pos[e, i, 0] + ped_vel[e, i, 0] * dt
        ny = ped_pos[e, i, 1] + ped_vel[e, i, 1] * dt
        r = ped_radius[e, i]
        # float64 and int64 arguments, as every caller passes (one compile); exact: r only
        # meets float64 values there
        ok = disc_walkable(nx, ny, np.float64(r), walkable, ox, oy, res, np.int64(ped_level[e, i]))
        if ok:
            for j in range(static_box.shape[1]):
                if static_active[e, j]:
                    b = static_box[e, j]
                    # culling: a box farther than r + hl + hw (+ 1 m) along an axis
                    # cannot overlap the disc (same outcome, no trigonometry)
                    reach = r + b[3] + b[4] + 1.0
                    if abs(nx - b[0]) > reach or abs(ny - b[1]) > reach:
                        continue
                    d = disc_box_distance(nx, ny, np.float64(r), b[0], b[1], b[2], b[3], b[4])
                    if d < 0.0:
                        ok = False
                        break
        if ok:
            ped_pos[e, i, 0] = nx
            ped_pos[e, i, 1] = ny
        else:
            ped_vel[e, i, 0] = 0.0
            ped_vel[e, i, 1] = 0.0
            blocked[e, i] = True


@njit(cache=True)
def goals_env(e, peds, scene, params) -> None:
    """Give a new goal to the pedestrians of environment ``e`` that reached theirs (within
    ``params.goal_reach``) or were blocked.

    Road mode (``params.walk_mode`` 0): new goals are uniform in the disc of radius
    ``peds.wander`` around the home point, on walkable ground (up to 16 tries, else
    home). Sidewalk mode (1, CARLA-like): :func:`sidewalk_goal`, which crosses the road
    between crossings with probability ``params.cross_factor``.

    :param e: the environment.
    :param peds: :class:`~drlth.sim.state.Pedestrians`: ``goal``, ``home``, ``goal_count``
        (the hash RNG's counter) and ``level`` (the new leg's walk permission) in/out;
        ``blocked``: a move was refused, pick a new goal.
    :param scene: :class:`~drlth.sim.state.Scene`: the walk levels and the grid.
    :param params: :class:`~drlth.sim.state.StepParams`: ``goal_seed``, ``goal_reach``,
        ``walk_mode``, ``cross_factor``.
    """
    ped_pos, ped_active, blocked = peds.pos, peds.active, peds.blocked
    ped_goal, ped_home, ped_wander, ped_standing, goal_count = peds[5:10]
    walkable, ox, oy, res = scene.walkable, scene.ox, scene.oy, scene.res
    seeds, reach, walk_mode = params.goal_seed, params.goal_reach, params.walk_mode
    M = ped_active.shape[1]
    for i in range(M):
        if not ped_active[e, i] or ped_standing[e, i]:
            continue
        dx = ped_goal[e, i, 0] - ped_pos[e, i, 0]
        dy = ped_goal[e, i, 1] - ped_pos[e, i, 1]
        if dx * dx + dy * dy > reach * reach and not blocked[e, i]:
            continue
        if walk_mode == 1:
            sidewalk_goal(e, i, peds, scene, params)
            continue
        gx = ped_home[e, i, 0]
        gy = ped_home[e, i, 1]
        for _ in range(16):
            goal_count[e, i] += 1
            u = uniform(seeds[e], i, goal_count[e, i], DRAW_GOAL_RADIUS)
            rr = ped_wander[e, i] * math.sqrt(u)
            aa = 2.0 * math.pi * uniform(seeds[e], i, goal_count[e, i], DRAW_GOAL_ANGLE)
            cx = ped_home[e, i, 0] + rr * math.cos(aa)
            cy = ped_home[e, i, 1] + rr * math.sin(aa)
            if point_allowed(cx, cy, walkable, ox, oy, res):
                gx = cx
                gy = cy
                break
        ped_goal[e, i, 0] = gx
        ped_goal[e, i, 1] = gy


@njit(cache=True)
def _segment_levels(x0, y0, x1, y1, scene, perm):
    """Walk the segment over the walk levels of ``scene`` (a
    :class:`~drlth.sim.state.Scene`: ``walkable``, ``ox``, ``oy``, ``res``) in steps of at
    most ``res``. Returns (the largest level met, or -1 when a sample leaves levels
    1..``perm``; the number of separate runs over road cells (level 4); the length of the
    segment over road cells [m]; whether it starts on a road cell)."""
    levels, ox, oy, res = scene.walkable, scene.ox, scene.oy, scene.res
    length = math.hypot(x1 - x0, y1 - y0)
    n = int(math.ceil(length / res)) + 1
    step = length / n
    top = 0
    runs = 0
    road_len = 0.0
    prev_road = False
    first_road = False
    ny, nx = levels.shape
    for k in range(n + 1):
        t = k / n
        col = int(math.floor((x0 + t * (x1 - x0) - ox) / res))
        row = int(math.floor((y0 + t * (y1 - y0) - oy) / res))
        if row < 0 or col < 0 or row >= ny or col >= nx:
            return -1, runs, road_len, first_road
        lv = levels[row, col]
        if lv == 0 or lv > perm:
            return -1, runs, road_len, first_road
        if lv > top:
            top = lv
        is_road = lv == WALK_PERM_ROAD
        if is_road:
            road_len += step
            if not prev_road:
                runs += 1
            if k == 0:
                first_road = True
        prev_road = is_road
    return top, runs, road_len, first_road


@njit(cache=True)
def sidewalk_goal(e, i, peds, scene, params):
    """The CARLA-like walker's next leg (:mod:`drlth.sim.walkers`): pedestrian ``i`` of
    environment ``e``.

    The goal is uniform in the disc of radius ``peds.wander`` around home, on a cell no
    higher than the home's walk level (a sidewalk walker's goals are on sidewalks; a
    walker homed on the road, where a town had no other room, keeps the road's), and
    the straight leg to it stays on sidewalks, shoulders and crosswalks (levels 1-3; so
    the road is crossed only at the crossings in front of junctions). With probability
    ``params.cross_factor`` the leg is a crossing between crossings instead: the goal is drawn
    within twice that radius, its straight line must run over road cells (level 4) in
    one stretch of at most ``WALK_MAX_CROSSING_M``, the pedestrian may enter them until
    the next leg, and the goal becomes its home (it lives on the other side now). A
    pedestrian whose body still overlaps the road (a crossing interrupted or just ended)
    keeps that permission, for a leg that leaves the road for good. Up to 16 draws for
    a crossing, then 16 for an ordinary leg; when none fits, the goal is the current
    position (a new draw at the next step).

    :param peds: :class:`~drlth.sim.state.Pedestrians`: ``goal``, ``home``, ``goal_count``
        (the hash RNG's counter) and ``level`` (the new leg's walk permission) in/out.
    :param scene: :class:`~drlth.sim.state.Scene`: the walk levels and the grid.
    :param params: :class:`~drlth.sim.state.StepParams`: ``goal_seed``, ``cross_factor``.
    """
    ped_pos, ped_goal, ped_home, ped_wander = peds.pos, peds.goal, peds.home, peds.wander
    goal_count, ped_level, radius = peds.goal_count, peds.level, peds.radius[e, i]
    levels, ox, oy, res = scene.walkable, scene.ox, scene.oy, scene.res
    seeds, cross_factor = params.goal_seed, params.cross_factor
    px = ped_pos[e, i, 0]
    py = ped_pos[e, i, 1]
    hx = ped_home[e, i, 0]
    hy = ped_home[e, i, 1]
    goal_count[e, i] += 1
    cross = uniform(seeds[e], i, goal_count[e, i], DRAW_GOAL_CROSS) < cross_factor
    # on the road when any part of its body overlaps a road cell (float64 arguments, as
    # every caller passes: one compile; exact, x, y and r only meet float64 values there)
    on_road = not disc_walkable(
        np.float64(px), np.float64(py), np.float64(radius), levels, ox, oy, res, WALK_PERM_SIDEWALK
    )
    home_level = 1
    for lv in range(1, WALK_PERM_ROAD + 1):
        home_level = lv
        if point_walkable(np.float64(hx), np.float64(hy), levels, ox, oy, res, lv):
            break
    for phase in range(2 if cross else 1):
        want_cross = cross and phase == 0
        perm = WALK_PERM_ROAD if (want_cross or on_road) else WALK_PERM_SIDEWALK
        if home_level > perm:
            perm = home_level
        radius = ped_wander[e, i] * (2.0 if want_cross else 1.0)
        for _ in range(16):
            goal_count[e, i] += 1
            rr = radius * math.sqrt(uniform(seeds[e], i, goal_count[e, i], DRAW_GOAL_RADIUS))
            aa = 2.0 * math.pi * uniform(seeds[e], i, goal_count[e, i], DRAW_GOAL_ANGLE)
            cx = hx + rr * math.cos(aa)
            cy = hy + rr * math.sin(aa)
            if not point_walkable(cx, cy, levels, ox, oy, res, home_level):
                continue
            top, runs, road_len, starts_on_road = _segment_levels(px, py, cx, cy, scene, perm)
            if top < 0:
                continue
            if want_cross:
                # one crossing, about straight over (not a walk along the road)
                if top < WALK_PERM_ROAD or runs != 1 or road_len > WALK_MAX_CROSSING_M:
                    continue
            elif runs > 1 or (runs == 1 and not starts_on_road):
                continue  # off the road for good: no second stretch over it
            ped_goal[e, i, 0] = cx
            ped_goal[e, i, 1] = cy
            ped_level[e, i] = perm
            if want_cross:
                ped_home[e, i, 0] = cx
                ped_home[e, i, 1] = cy
            return
    ped_goal[e, i, 0] = px
    ped_goal[e, i, 1] = py
    ped_level[e, i] = WALK_PERM_ROAD if on_road else WALK_PERM_SIDEWALK


@njit(cache=True)
def preferred_velocities(
    ped_pos: np.ndarray,
    ped_goal: np.ndarray,
    ped_vpref: np.ndarray,
    ped_active: np.ndarray,
    ped_standing: np.ndarray,
    out: np.ndarray,  # [E, Mp, 2]
    slow_radius: float,
) -> None:
    """Preferred velocity toward the goal at the preferred speed, slowing inside ``slow_radius``."""
    E, M = ped_active.shape
    for e in range(E):
        for i in range(M):
            out[e, i, 0] = 0.0
            out[e, i, 1] = 0.0
            if not ped_active[e, i] or ped_standing[e, i]:
                continue
            dx = ped_goal[e, i, 0] - ped_pos[e, i, 0]
            dy = ped_goal[e, i, 1] - ped_pos[e, i, 1]
            d = math.sqrt(dx * dx + dy * dy)
            if d < 1e-6:
                continue
            speed = ped_vpref[e, i] * min(1.0, d / slow_radius)
            out[e, i, 0] = dx / d * speed
            out[e, i, 1] = dy / d * speed


@njit(cache=True)
def robot_env(e, robot, peds, veh, cyc, scene, dt: float, buf) -> None:
    """Move the robot of environment ``e`` by one physics sub-step and record its first
    collision.

    An environment that already collided during this control step keeps its
    first collision class; the robot still moves (the env ends the episode).

    :param e: the environment.
    :param robot: :class:`~drlth.sim.state.Robot`: the pose in/out, the commands and
        the box's half length and width.
    :param peds: :class:`~drlth.sim.state.Pedestrians`, ``veh``
        :class:`~drlth.sim.state.Vehicles` and ``cyc`` :class:`~drlth.sim.state.Cyclists`:
        what the robot may hit.
    :param scene: :class:`~drlth.sim.state.Scene`: the static boxes and the drivable grid.
    :param dt: the sub-step [s].
    :param buf: :class:`~drlth.sim.state.StepBuffers`: its ``collision`` (int8 [E], first
        collision class of the control step) and ``min_ped`` (float64 [E], smallest
        pedestrian distance [m]), in/out.
    """
    collision, min_ped = buf.collision, buf.min_ped
    pose, v, w = robot[:3]
    x, y, yaw = unicycle_step(pose[e, 0], pose[e, 1], pose[e, 2], v[e], w[e], dt)
    pose[e, 0] = x
    pose[e, 1] = y
    pose[e, 2] = wrap_angle(yaw)
    code, dmin = robot_collision(e, robot, peds, veh, cyc, scene)
    if collision[e] == NO_COLLISION:
        collision[e] = code
    if dmin < min_ped[e]:
        min_ped[e] = dmin


class SpawnArea(NamedTuple):
    """Where the pedestrians of one environment may spawn, and what they keep clear of
    (built by :meth:`EpisodeLayout._place_pedestrians
    <drlth.sim.layout.EpisodeLayout._place_pedestrians>`), read only."""

    walkable: np.ndarray  #: uint8 [Y, X] walk levels (:mod:`drlth.sim.walkers`)
    ox: float  #: grid origin x [m]
    oy: float  #: grid origin y [m]
    res: float  #: grid cell size [m]
    statics: np.ndarray  #: float32 [Ms, 5] the active static boxes: cx, cy, yaw, hl, hw
    veh_pos: np.ndarray  #: float32 [Mv, 2] [m]
    veh_active: np.ndarray  #: bool [Mv]


@njit(cache=True)
def disc_free(
    px: float,
    py: float,
    r: float,
    area,  # SpawnArea
    placed: np.ndarray,  # [M, 3] float64 x, y, r of the pedestrians placed so far
    n_placed: int,
    perm: int = 255,  # largest walk level of the spot (1: sidewalk only; default: any)
) -> bool:
    """True when a new pedestrian disc may spawn at (px, py) in ``area`` (a
    :class:`SpawnArea`): on walkable ground (walk levels 1..``perm``), clear of the static
    boxes (0.1 m), the pedestrians placed so far (0.1 m) and the vehicles (3 m)."""
    walkable, ox, oy, res, statics, veh_pos, veh_active = area
    if not disc_walkable(px, py, r, walkable, ox, oy, res, perm):
        return False
    for j in range(statics.shape[0]):
        b = statics[j]
        if disc_box_distance(px, py, r + 0.1, b[0], b[1], b[2], b[3], b[4]) < 0.0:
            return False
    for j in range(n_placed):
        dx = px - placed[j, 0]
        dy = py - placed[j, 1]
        rr = r + placed[j, 2] + 0.1
        if dx * dx + dy * dy < rr * rr:
            return False
    for k in range(veh_pos.shape[0]):
        if veh_active[k]:
            if math.hypot(veh_pos[k, 0] - px, veh_pos[k, 1] - py) < 3.0 + r:
                return False
    return True


@njit(cache=True)
def pack_primitives(peds, veh, cyc, scene, params, discs, boxes, lo, hi):
    """The sensor primitives (robot excluded) of envs ``lo`` to ``hi - 1``, written in
    place (the step kernel calls it per env, ``World._pack_primitives`` on all of them:
    one function, not a per-env one and a loop over it, so it compiles once).

    ``discs`` [E, Mp + Mc, 4] (x, y, r, h): pedestrians then cyclists; ``boxes``
    [E, Mv + Ms, 6] (cx, cy, yaw, hl, hw, h): vehicles then static obstacles. An
    inactive agent gets r = 0 (disc) or hl = hw = 0 (box); an inactive vehicle also
    h = 0. The same values as ``TrafficState.cyclist_discs`` / ``vehicle_boxes`` and
    the array code this replaces (World._pack_primitives), in one pass.

    :param peds: :class:`~drlth.sim.state.Pedestrians`, ``veh``
        :class:`~drlth.sim.state.Vehicles` and ``cyc`` :class:`~drlth.sim.state.Cyclists`.
    :param scene: :class:`~drlth.sim.state.Scene`: the static boxes.
    :param params: :class:`~drlth.sim.state.StepParams`: ``ped_height``, ``cyc_height``
        and ``veh_height``.
    :param discs: float32 [E, Mp + Mc, 4] out; ``boxes``: float32 [E, Mv + Ms, 6] out.
    :param lo: the first env; ``hi``: one past the last.
    """
    ped_pos, ped_radius, ped_active = peds.pos, peds.radius, peds.active
    cyc_pos, cyc_radius, cyc_active = cyc.pos, cyc.radius, cyc.active
    veh_pos, veh_yaw, veh_active = veh.pos, veh.yaw, veh.active
    veh_length, veh_width = veh.length, veh.width
    static_box, static_height, static_active = scene[:3]
    ped_height, cyc_height, veh_height = params.ped_height, params.cyc_height, params.veh_height
    Mp = ped_active.shape[1]
    Mc = cyc_active.shape[1]
    Mv = veh_active.shape[1]
    Ms = static_active.shape[1]
    for e in range(lo, hi):
        for i in range(Mp):
            discs[e, i, 0] = ped_pos[e, i, 0]
            discs[e, i, 1] = ped_pos[e, i, 1]
            discs[e, i, 2] = ped_radius[e, i] if ped_active[e, i] else 0.0
            discs[e, i, 3] = ped_height
        for i in range(Mc):
            act = cyc_active[e, i]
            discs[e, Mp + i, 0] = cyc_pos[e, i, 0]
            discs[e, Mp + i, 1] = cyc_pos[e, i, 1]
            discs[e, Mp + i, 2] = cyc_radius[e, i] if act else 0.0
            discs[e, Mp + i, 3] = cyc_height if act else 0.0
        for i in range(Mv):
            act = veh_active[e, i]
            boxes[e, i, 0] = veh_pos[e, i, 0]
            boxes[e, i, 1] = veh_pos[e, i, 1]
            boxes[e, i, 2] = veh_yaw[e, i]
            boxes[e, i, 3] = 0.5 * veh_length[e, i] if act else 0.0
            boxes[e, i, 4] = 0.5 * veh_width[e, i] if act else 0.0
            boxes[e, i, 5] = veh_height if act else 0.0
        for i in range(Ms):
            act = static_active[e, i]
            boxes[e, Mv + i, 0] = static_box[e, i, 0]
            boxes[e, Mv + i, 1] = static_box[e, i, 1]
            boxes[e, Mv + i, 2] = static_box[e, i, 2]
            boxes[e, Mv + i, 3] = static_box[e, i, 3] if act else 0.0
            boxes[e, Mv + i, 4] = static_box[e, i, 4] if act else 0.0
            boxes[e, Mv + i, 5] = static_height[e, i]


class Subgoals(NamedTuple):
    """The robots' routes as subgoals (``World``'s ``subgoals``, ``subgoal_index`` and
    ``n_subgoals``)."""

    points: np.ndarray  #: float64 [E, G, 2] [m]
    index: np.ndarray  #: int64 [E] the current target, in/out
    count: np.ndarray  #: int64 [E] subgoals of each route (the rest of G is padding)


class HeadingGrid(NamedTuple):
    """The lane direction under each map cell (``World.lane_heading``), read only."""

    heading: np.ndarray  #: float32 [Y, X] [rad], NaN off the lanes
    ox: float  #: grid origin x [m]
    oy: float  #: grid origin y [m]
    res: float  #: grid cell size [m]


class RouteOutcome(NamedTuple):
    """What :func:`route_progress` writes, per env [E] (out)."""

    d_target: np.ndarray  #: float64 [E] distance to the step's target [m]
    switched: np.ndarray  #: bool [E] the next subgoal became the target
    d_new: np.ndarray  #: float64 [E] distance to the new target [m]
    success: np.ndarray  #: bool [E] the final goal was reached without a collision
    wrong_way: np.ndarray  #: bool [E] heading against the lane direction


@njit(cache=True)
def route_progress(
    pose: np.ndarray,  # [E, 3] float64
    route,  # Subgoals
    collision: np.ndarray,  # [E] int8
    goal_reach: float,
    subgoal_reach: float,
    subgoal_pass: float,
    lanes,  # HeadingGrid
    out,  # RouteOutcome
) -> None:
    """The route bookkeeping at the end of a control step, per env.

    Distance to the current target; success (the last subgoal within ``goal_reach``
    without a collision); a switch to the next subgoal within ``subgoal_reach``, or within
    ``subgoal_pass`` once the robot has passed it (its offset from the subgoal points along
    the route's next leg; ``subgoal_pass`` <= ``subgoal_reach`` turns this off), with
    ``route.index`` advanced, and the distance to the new target; and whether the
    robot heads more than 90 deg away from the lane direction under it (as
    ``World.wrong_way``). The same values as the array code of ``World.step``.

    :param route: :class:`Subgoals`; ``lanes``: :class:`HeadingGrid`; ``out``:
        :class:`RouteOutcome`.
    """
    subgoals, subgoal_index, n_subgoals = route
    lane_heading, ox, oy, res = lanes
    d_target, switched, d_new, success, wrong_way = out
    ny, nx = lane_heading.shape
    for e in range(pose.shape[0]):
        x = pose[e, 0]
        y = pose[e, 1]
        idx = subgoal_index[e]
        d = math.hypot(subgoals[e, idx, 0] - x, subgoals[e, idx, 1] - y)
        last = idx >= n_subgoals[e] - 1
        d_target[e] = d
        success[e] = last and d < goal_reach and collision[e] == NO_COLLISION
        sw = (not last) and d < subgoal_reach
        if (not last) and (not sw) and d < subgoal_pass:
            lx = subgoals[e, idx + 1, 0] - subgoals[e, idx, 0]
            ly = subgoals[e, idx + 1, 1] - subgoals[e, idx, 1]
            sw = (x - subgoals[e, idx, 0]) * lx + (y - subgoals[e, idx, 1]) * ly > 0.0
        switched[e] = sw
        if sw:
            idx += 1
        subgoal_index[e] = idx
        d_new[e] = math.hypot(subgoals[e, idx, 0] - x, subgoals[e, idx, 1] - y)
        col = int(math.floor((x - ox) / res))
        row = int(math.floor((y - oy) / res))
        ww = False
        if 0 <= row < ny and 0 <= col < nx:
            # NaN (no lane) compares false: not the wrong way
            ww = math.cos(pose[e, 2] - float(lane_heading[row, col])) < 0.0
        wrong_way[e] = ww
