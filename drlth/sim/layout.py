"""The episode layout of a :class:`~drlth.sim.world.World`: what a reset places.

:class:`EpisodeLayout` (a base of ``World``) lays out one environment's episode from that
environment's ``numpy.random.Generator``: the route and the robot's start, the episode's
bookkeeping and weather, then the static obstacles (and the crowd model's obstacle
polygons, :func:`_copy_obstacle_row`), the vehicles and cyclists, and the pedestrians
(:func:`_place_pedestrian_spots`). Statics and traffic keep clear of the robot's start
and the goal (:func:`_discs`), pedestrians of the start.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.errors import SpawnError
from drlth.sim.crowd import build_obstacles
from drlth.sim.kernels import SpawnArea, disc_free
from drlth.sim.scenario import (
    DENSITY_SEGMENT_LENGTH_M,
    DENSITY_SEGMENT_WIDTH_M,
    Route,
    sample_route,
)
from drlth.sim.sensors.config import Weather
from drlth.sim.traffic.spawn import spawn_cyclists, spawn_vehicles, write_env
from drlth.sim.traffic.static import place_static_obstacles
from drlth.sim.walkers import (
    CROWD_MODES,
    PERM_ROAD,
    PERM_SIDEWALK,
    WALK_SHOULDER,
    WALK_SIDEWALK,
)

WEATHERS = tuple(w.name.lower() for w in Weather)
"""Weather names (:attr:`~drlth.sim.world.WorldConfig.weather`), by code."""


class EpisodeLayout:
    """Episode resets of :class:`~drlth.sim.world.World`, which it is a base of: the
    methods read the world's scenario, config, town and lane graph and write its state
    arrays (built in ``World.__init__``); the first pedestrian goals come from the
    world's ``_update_goals``."""

    def reset_env(self, e: int, rng: np.random.Generator) -> None:
        """Lay out a new episode in environment ``e`` from ``rng``.

        :raises SpawnError: when the scenario cannot be placed (bounded attempts).
        """
        cfg, sc = self.config, self.scenario
        self.seed[e] = np.uint64(rng.integers(0, 2**63 - 1))
        length = sc.route_length_m * (1.0 + sc.route_spread * float(rng.uniform(-1.0, 1.0)))
        route = sample_route(
            self.town,
            rng,
            length,
            sc.subgoal_spacing_m,
            cfg.max_spawn_attempts,
            sc.subgoal_max_deviation_m,
        )
        self.routes[e] = route
        start = route.points[0]
        self.robot_pose[e] = (start[0], start[1], route.yaw[0])
        self.robot_v[e] = 0.0
        self.robot_w[e] = 0.0
        G = len(route.subgoals)
        if G > self.subgoals.shape[1]:
            grown = np.zeros((self.num_envs, G, 2), np.float64)
            grown[:, : self.subgoals.shape[1]] = self.subgoals
            self.subgoals = grown
        self.subgoals[e, :G] = route.subgoals
        self.n_subgoals[e] = G
        self.subgoal_index[e] = 0
        self.steps[e] = 0
        self.time[e] = 0.0
        self.time_limit[e] = route.length / cfg.time_limit_speed + cfg.time_limit_slack_s
        if cfg.weather == "random":
            self.weather[e] = int(rng.integers(len(WEATHERS)))
        else:
            self.weather[e] = WEATHERS.index(cfg.weather)
        keep = [(start[0], start[1], cfg.spawn_clearance_m), (*route.points[-1], 3.0)]
        self._place_static(e, rng, route, keep)
        self._place_traffic(e, rng, keep)
        self._place_pedestrians(e, rng, route)

    def _place_static(self, e, rng, route: Route, keep) -> None:
        sc = self.scenario
        self.static_active[e] = False
        n = sc.parked_cars + sc.barriers
        if n:
            boxes, heights = place_static_obstacles(
                self.town,
                rng,
                sc.parked_cars,
                sc.barriers,
                keep_clear=_discs(keep, route.points[::2], 1.2),
            )
            self.static_box[e, :n] = boxes
            self.static_height[e, :n] = heights
            self.static_active[e, :n] = True
        # the crowd model's obstacle polygons for this env only
        sub = self.static_box[e : e + 1].copy()
        sub[0, ~self.static_active[e]] = 0.0
        single = build_obstacles(sub[:, self.static_active[e]], num_envs=1)
        if single.capacity > self.obstacles.capacity:
            boxes = self.static_box.copy()
            boxes[~self.static_active] = 0.0
            rows = [
                build_obstacles(boxes[i : i + 1][:, self.static_active[i]], num_envs=1)
                for i in range(self.num_envs)
            ]
            cap = max(r.capacity for r in rows) * 2
            self.obstacles = _stack_obstacles(rows, cap)
        else:
            _copy_obstacle_row(self.obstacles, e, single)

    def _place_traffic(self, e, rng, keep) -> None:
        sc, cfg = self.scenario, self.config
        veh = cyc = None
        act = self.static_active[e]
        sb = self.static_box[e, act]
        # (x, y, r) rows of the statics: float32 hypot, as the scalar np.hypot of a row gave
        keep = _discs(keep, sb[:, :2], np.hypot(sb[:, 3], sb[:, 4]).astype(np.float64) + 0.5)
        if sc.vehicles:
            veh = spawn_vehicles(
                self.graph, rng, sc.vehicles, keep_clear=keep, max_attempts=cfg.max_spawn_attempts
            )
        if sc.cyclists:
            kc = keep if veh is None else _discs(keep, veh.pos, 3.0)
            cyc = spawn_cyclists(
                self.graph, rng, sc.cyclists, keep_clear=kc, max_attempts=cfg.max_spawn_attempts
            )
        write_env(self.traffic, e, int(rng.integers(0, 2**63 - 1)), veh, cyc, initial_speed=0.5)
        # static obstacles must not overlap moving traffic at spawn: drop such statics
        if veh is not None and self.static_active[e].any():
            js = np.flatnonzero(self.static_active[e])
            b = self.static_box[e, js]  # [J, 5] float32, vehicles [Mv, 2] float32
            d = np.hypot(veh.pos[None, :, 0] - b[:, None, 0], veh.pos[None, :, 1] - b[:, None, 1])
            hit = np.any(d < (b[:, 3] + 3.0)[:, None], axis=1)
            self.static_active[e, js[hit]] = False

    def _place_pedestrians(self, e, rng, route: Route) -> None:
        sc, cfg = self.scenario, self.config
        M = sc.pedestrians
        self.ped_active[e] = False
        self.ped_vel[e] = 0.0
        if M == 0:
            return
        # a draw is (k, a, bx, by): the spot pts[k] + a * (bx, by), (bx, by) the route normal
        # at k or a unit vector; _ped_spot_free does the arithmetic and the checks
        s0, s1 = (float(v) for v in route.points[0])
        pts = np.ascontiguousarray(route.points, np.float64)
        normals = np.ascontiguousarray(np.stack([-np.sin(route.yaw), np.cos(route.yaw)], axis=1))
        n_pts = len(pts)
        n_route = int(round(sc.ped_on_route_fraction * M))
        placed = np.zeros((M, 3), np.float64)  # x, y, r of the pedestrians placed so far
        statics = np.ascontiguousarray(self.static_box[e, self.static_active[e]])
        tr = self.traffic
        area = SpawnArea(
            self.walkable, self.ox, self.oy, self.res, statics, tr.veh_pos[e], tr.veh_active[e]
        )
        seg_lo = min(10.0, max(0.0, route.length - DENSITY_SEGMENT_LENGTH_M))
        density = sc.density is not None
        if density:
            half_lane = self.__dict__.get("_half_lane")
            if half_lane is None:
                half_lane = self._half_lane = 0.5 * float(np.median(self.town.lane_width))
        clearance = cfg.spawn_clearance_m
        sidewalk = self.walk_mode == CROWD_MODES["sidewalk"] and not density
        perm_home = WALK_SIDEWALK if sidewalk else PERM_ROAD
        perm_fallback = WALK_SHOULDER if sidewalk else PERM_ROAD
        band = sc.ped_route_band_m
        if band is None:
            band = 12.0 if sidewalk else 6.0
        r_lo, r_hi = cfg.ped_radius
        v_lo, v_hi = cfg.ped_speed
        standing = np.zeros(M, bool)
        vpref = np.zeros(M, np.float64)
        ignore = np.zeros(M, bool)
        rule = SpotRule(
            n_route,
            density,
            seg_lo,
            half_lane if density else 0.0,
            min(n_pts - 1, 12),
            float(band),
            cfg.max_spawn_attempts,
            perm_home,
            perm_fallback,
        )
        traits = PedTraits(
            r_lo,
            r_hi - r_lo,
            v_lo,
            v_hi - v_lo,
            sc.ped_standing_fraction,
            sc.ped_ignore_robot_fraction,
        )
        out = PlacedPeds(placed, standing, vpref, ignore)
        spots = RouteSpots(pts, normals, s0, s1, clearance)
        failed = _place_pedestrian_spots(rng, M, spots, rule, traits, area, out)
        if failed >= 0:
            raise SpawnError(
                f"could not place pedestrian {failed + 1} of {M} on {sc.town} after "
                f"{cfg.max_spawn_attempts} attempts: the crowd does not fit the area"
            )
        self.ped_pos[e, :M] = placed[:, :2]
        self.ped_home[e, :M] = placed[:, :2]
        self.ped_radius[e, :M] = placed[:, 2]
        self.ped_standing[e, :M] = standing
        self.ped_vpref[e, :M] = vpref
        self.ped_ignore_robot[e, :M] = ignore
        self.ped_wander[e, :M] = (
            min(sc.ped_wander_radius_m, 4.0) if sc.density is not None else sc.ped_wander_radius_m
        )
        self.ped_goal[e, :M] = placed[:, :2]
        self.ped_active[e, :M] = True
        self.ped_goal_count[e] = 0
        self.ped_level[e] = PERM_SIDEWALK if sidewalk else PERM_ROAD
        # first goals: force a goal draw for everyone
        self.ped_blocked[e] = True
        self._update_goals(np.arange(e, e + 1))
        self.ped_blocked[e] = False


def _discs(head, xy, r) -> np.ndarray:
    """float64 [N, 3] keep-clear discs: the (x, y, r) rows ``head`` (a list or an array),
    then the points ``xy`` [K, 2] with radius ``r`` (a scalar or [K])."""
    head = np.asarray(head, np.float64).reshape(-1, 3)
    tail = np.empty((len(xy), 3), np.float64)
    tail[:, :2] = xy
    tail[:, 2] = r
    return np.concatenate([head, tail])


class RouteSpots(NamedTuple):
    """The spots a pedestrian may be drawn around: the route and the robot's start,
    read only."""

    pts: np.ndarray  #: float64 [K, 2] the route's points [m]
    normals: np.ndarray  #: float64 [K, 2] the route's unit normals at them
    s0: float  #: the robot's start x [m]
    s1: float  #: the robot's start y [m]
    clearance: float  #: no pedestrian within this of the start [m]


class SpotDraw(NamedTuple):
    """One drawn spot: ``pts[k] + a * (bx, by)``, with (bx, by) the route normal at k
    when ``on_normal``."""

    k: int  #: int64 index of the route point
    a: float  #: float64 offset [m]
    bx: float  #: float64 unit direction x (unused when ``on_normal``)
    by: float  #: float64 unit direction y (unused when ``on_normal``)
    on_normal: bool  #: offset along the route normal at k


class SpotRule(NamedTuple):
    """Where a new episode's pedestrians are drawn (:func:`_place_pedestrian_spots`)."""

    n_route: int  #: int64 the first ``n_route`` are drawn across the route
    density: bool  #: all on the density sweep's segment
    seg_lo: float  #: float64 the segment's first route point (as an arc length) [m]
    half_lane: float  #: float64 the segment's offset from the route [m] (0.0 off the sweep)
    k_lo: int  #: int64 the first route point of the across-the-route draws
    band: float  #: float64 half-width of the across-the-route band [m]
    max_attempts: int  #: int64 draws per pedestrian (and per fallback)
    perm: int  #: int64 highest walk level of a spot
    perm_fallback: int  #: int64 highest walk level of the fallback draws


class PedTraits(NamedTuple):
    """The uniform draws of a pedestrian's radius and speed, the shares that stand and
    that ignore the robot (all float64)."""

    r_lo: float  #: smallest radius [m]
    r_span: float  #: largest minus smallest radius [m]
    v_lo: float  #: smallest preferred speed [m/s]
    v_span: float  #: largest minus smallest preferred speed [m/s]
    f_stand: float  #: share standing
    f_ignore: float  #: share ignoring the robot


class PlacedPeds(NamedTuple):
    """What :func:`_place_pedestrian_spots` writes, per pedestrian [M] (out)."""

    placed: np.ndarray  #: float64 [M, 3] x, y, r [m]
    standing: np.ndarray  #: bool [M]
    vpref: np.ndarray  #: float64 [M] preferred speed [m/s] (0 when standing)
    ignore: np.ndarray  #: bool [M] ignores the robot


@njit(cache=True)
def _place_pedestrian_spots(rng, M, spots, rule, traits, area, out):
    """Draw and place the M pedestrians of a new episode from ``rng`` (a NumPy Generator:
    Numba's draws are NumPy's, from the same state) around ``spots`` (a
    :class:`RouteSpots`), by ``rule`` (a :class:`SpotRule`) and ``traits`` (a
    :class:`PedTraits`), into ``out`` (a :class:`PlacedPeds`). Per pedestrian: its radius,
    then spots until one is free (``_ped_spot_free`` in ``area``, a
    :class:`~drlth.sim.kernels.SpawnArea`, on walk levels 1..``perm``; when
    ``perm_fallback`` differs, ``max_attempts`` more on levels 1..``perm_fallback``, then
    ``max_attempts`` more anywhere walkable): on the
    density segment, across the route within ``band`` metres of it (the first
    ``n_route``) or around a route point; then standing, preferred
    speed, ignoring the robot. Uniforms are ``low + (high - low) * random()``, which is
    what ``Generator.uniform`` computes. Returns -1, or the index of the pedestrian that
    found no spot in ``max_attempts``."""
    pts = spots.pts
    n_route, density, seg_lo, half_lane, k_lo, band, max_attempts, perm, perm_fallback = rule
    r_lo, r_span, v_lo, v_span, f_stand, f_ignore = traits
    placed, standing, vpref, ignore = out
    n_pts = pts.shape[0]
    two_pi = 2 * np.pi
    for i in range(M):
        r = r_lo + r_span * rng.random()
        ok = False
        n_try = max_attempts if perm_fallback == perm else 3 * max_attempts
        for _attempt in range(n_try):
            pm = perm
            if _attempt >= 2 * max_attempts:
                pm = 255  # any walkable cell, as the road crowd
            elif _attempt >= max_attempts:
                pm = perm_fallback
            if density:
                # the sweep's 30 m x 8 m segment, centred on the road centre line
                k = int(min(n_pts - 1, seg_lo + (0.0 + DENSITY_SEGMENT_LENGTH_M * rng.random())))
                a = half_lane + (-0.5 + 1.0 * rng.random()) * DENSITY_SEGMENT_WIDTH_M
                bx = 0.0
                by = 0.0
                on_normal = True
            elif i < n_route:
                k = rng.integers(k_lo, n_pts)
                a = -band + (2.0 * band) * rng.random()
                bx = 0.0
                by = 0.0
                on_normal = True
            else:
                k = rng.integers(0, n_pts)
                ang = 0.0 + two_pi * rng.random()
                bx = math.cos(ang)
                by = math.sin(ang)
                a = 3.0 + 17.0 * rng.random()
                on_normal = False
            if _ped_spot_free(SpotDraw(k, a, bx, by, on_normal), spots, r, area, placed, i, pm):
                ok = True
                break
        if not ok:
            return i
        st = rng.random() < f_stand
        standing[i] = st
        vpref[i] = 0.0 if st else v_lo + v_span * rng.random()
        ignore[i] = rng.random() < f_ignore
    return -1


@njit(cache=True)
def _ped_spot_free(draw, spots, r, area, placed, i, perm):
    """Whether pedestrian i of radius r fits at the spot ``draw`` (a :class:`SpotDraw`:
    pts[k] + a * (bx, by), with (bx, by) the route normal at k when ``on_normal``) of
    ``spots`` (a :class:`RouteSpots`): outside the robot's start clearance and free in
    ``area`` (:func:`~drlth.sim.kernels.disc_free`). On success the spot goes into
    ``placed[i]``."""
    k, a, bx, by, on_normal = draw
    pts, normals, s0, s1, clearance = spots
    if on_normal:
        bx = normals[k, 0]
        by = normals[k, 1]
    p0 = pts[k, 0] + a * bx
    p1 = pts[k, 1] + a * by
    if math.hypot(p0 - s0, p1 - s1) < clearance:
        return False
    if not disc_free(p0, p1, r, area, placed, i, perm):
        return False
    placed[i, 0] = p0
    placed[i, 1] = p1
    placed[i, 2] = r
    return True


def _copy_obstacle_row(dst, e: int, src) -> None:
    n = int(src.count[0])
    for name in ("point", "direction", "next", "prev", "convex", "polygon", "closed"):
        a = getattr(dst, name)
        a[e] = 0
        a[e, :n] = getattr(src, name)[0, :n]
    for name in ("tree_edge", "tree_left", "tree_right"):
        a = getattr(dst, name)
        a[e] = -1
        a[e, :n] = getattr(src, name)[0, :n]
    dst.count[e] = n


def _stack_obstacles(rows, cap: int):
    from drlth.sim.crowd.obstacles import ObstacleSet

    E = len(rows)
    out = ObstacleSet(
        np.zeros((E, cap, 2), np.float32),
        np.zeros((E, cap, 2), np.float32),
        np.zeros((E, cap), np.int32),
        np.zeros((E, cap), np.int32),
        np.zeros((E, cap), np.bool_),
        np.zeros((E, cap), np.int32),
        np.zeros((E, cap), np.bool_),
        np.zeros(E, np.int32),
        np.full((E, cap), -1, np.int32),
        np.full((E, cap), -1, np.int32),
        np.full((E, cap), -1, np.int32),
    )
    for e, r in enumerate(rows):
        _copy_obstacle_row(out, e, r)
    return out
