"""ORCA robot: the robot runs ORCA (optimal reciprocal collision avoidance)
against the observed agents, then turns the chosen holonomic velocity into a
unicycle command (v, w).

The half-plane construction and the 2-D / 3-D linear programs follow the
published ORCA algorithm (van den Berg et al., "Reciprocal n-body collision
avoidance", 2011) as in RVO2; this is an independent, scalar, float64
implementation for one robot. The robot is a disc circumscribing its 2.2 m x
1.5 m footprint. Nearby LiDAR hits enter as static discs (full
responsibility), agents as moving discs: pedestrians, who avoid too, take half
of the avoidance (``ped_responsibility``), every other class none. Static
obstacles and stopped vehicles come from the LiDAR only, moving vehicles as
chains of discs (:func:`~drlth.planners.base.moving_discs`). With ``bev`` in
the observation, the nearest cells the LiDAR saw off the road
(:func:`~drlth.planners.base.known_offroad`) enter as static points too.

Unicycle conversion: with u the ORCA velocity in the robot frame at angle
theta from the heading, ``w = clip(theta / turn_time_s)``,
``v = |u| cos(theta)`` (0 when the velocity points backwards).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drlth.envs.robot import HALF_LENGTH, HALF_WIDTH, V_MAX
from drlth.planners.base import (
    clip_action,
    goal_xy,
    known_offroad,
    lidar_points,
    moving_discs,
    offroad_points,
    require,
    velocity,
)

EPS = 1e-5


@dataclass(frozen=True)
class ORCAConfig:
    """Parameters of :class:`ORCAPlanner`."""

    radius_m: float = math.hypot(HALF_LENGTH, HALF_WIDTH) + 0.1  #: robot disc radius [m]
    v_pref: float = 2.0  #: preferred speed [m/s]
    tau_s: float = 3.0  #: time horizon against agents [s]
    tau_obst_s: float = 1.5  #: time horizon against LiDAR hits [s]
    dt: float = 0.1  #: control period [s] (cut-off when already colliding)
    neighbor_dist_m: float = 10.0  #: agents farther than this are ignored [m]
    max_neighbors: int = 10  #: nearest agents considered
    max_lidar_points: int = 12  #: nearest LiDAR hits considered
    lidar_dist_m: float = 5.0  #: LiDAR hits farther than this are ignored [m]
    lidar_point_radius_m: float = 0.05  #: radius given to a LiDAR hit [m]
    use_bev: bool = True  #: road edges seen in ``bev`` enter as static points (when given)
    max_offroad_points: int = 12  #: nearest known off-road BEV cells considered
    offroad_dist_m: float = 4.0  #: off-road cells farther than this are ignored [m]
    ped_responsibility: float = 0.5  #: share of avoidance the robot takes vs a pedestrian
    turn_time_s: float = 0.6  #: heading error is corrected in about this time [s]
    slow_radius_m: float = 2.0  #: v_pref scales down linearly inside this goal distance [m]
    road_guard_s: float = 1.0  #: the command's footprint must stay on the road this long [s]
    road_margin_m: float = 0.1  #: footprint inflation for the road guard [m]


def _det(a, b) -> float:
    return a[0] * b[1] - a[1] * b[0]


def orca_line(p_rel, v_rel, radius, tau, dt, v_self, responsibility):
    """ORCA half-plane for the robot against one neighbour.

    :param p_rel: neighbour position minus robot position [m] (2,).
    :param v_rel: robot velocity minus neighbour velocity [m/s] (2,).
    :param radius: combined radius [m].
    :returns: (point, direction): permitted velocities v satisfy
        ``det(direction, point - v) <= 0``.
    """
    px, py = p_rel
    dist_sq = px * px + py * py
    r_sq = radius * radius
    if dist_sq > r_sq:
        wx, wy = v_rel[0] - px / tau, v_rel[1] - py / tau
        w_len_sq = wx * wx + wy * wy
        dot1 = wx * px + wy * py
        if dot1 < 0.0 and dot1 * dot1 > r_sq * w_len_sq:
            w_len = math.sqrt(w_len_sq)
            ux, uy = wx / w_len, wy / w_len
            direction = (uy, -ux)
            u = ((radius / tau - w_len) * ux, (radius / tau - w_len) * uy)
        else:
            leg = math.sqrt(dist_sq - r_sq)
            if _det((px, py), (wx, wy)) > 0.0:
                direction = ((px * leg - py * radius) / dist_sq, (px * radius + py * leg) / dist_sq)
            else:
                direction = (
                    -(px * leg + py * radius) / dist_sq,
                    -(-px * radius + py * leg) / dist_sq,
                )
            dot2 = v_rel[0] * direction[0] + v_rel[1] * direction[1]
            u = (dot2 * direction[0] - v_rel[0], dot2 * direction[1] - v_rel[1])
    else:
        inv = 1.0 / dt
        wx, wy = v_rel[0] - inv * px, v_rel[1] - inv * py
        w_len = math.hypot(wx, wy)
        if w_len < EPS:
            wx, wy, w_len = -px, -py, max(math.hypot(px, py), EPS)
        ux, uy = wx / w_len, wy / w_len
        direction = (uy, -ux)
        u = ((radius * inv - w_len) * ux, (radius * inv - w_len) * uy)
    point = (v_self[0] + responsibility * u[0], v_self[1] + responsibility * u[1])
    return point, direction


def _lp1(lines, no, radius, opt, dir_opt):
    pt, d = lines[no]
    dot = pt[0] * d[0] + pt[1] * d[1]
    disc = dot * dot + radius * radius - (pt[0] ** 2 + pt[1] ** 2)
    if disc < 0.0:
        return None
    s = math.sqrt(disc)
    t_left, t_right = -dot - s, -dot + s
    for i in range(no):
        pi, di = lines[i]
        denom = _det(d, di)
        numer = _det(di, (pt[0] - pi[0], pt[1] - pi[1]))
        if abs(denom) <= EPS:
            if numer < 0.0:
                return None
            continue
        t = numer / denom
        if denom >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return None
    if dir_opt:
        t = t_right if opt[0] * d[0] + opt[1] * d[1] > 0.0 else t_left
    else:
        t = d[0] * (opt[0] - pt[0]) + d[1] * (opt[1] - pt[1])
        t = min(max(t, t_left), t_right)
    return (pt[0] + t * d[0], pt[1] + t * d[1])


def _lp2(lines, radius, opt, dir_opt):
    if dir_opt:
        result = (opt[0] * radius, opt[1] * radius)
    elif opt[0] ** 2 + opt[1] ** 2 > radius * radius:
        n = math.hypot(*opt)
        result = (opt[0] / n * radius, opt[1] / n * radius)
    else:
        result = tuple(opt)
    for i, (pt, d) in enumerate(lines):
        if _det(d, (pt[0] - result[0], pt[1] - result[1])) > 0.0:
            new = _lp1(lines, i, radius, opt, dir_opt)
            if new is None:
                return i, result
            result = new
    return len(lines), result


def _lp3(lines, begin, radius, result):
    distance = 0.0
    for i in range(begin, len(lines)):
        pi, di = lines[i]
        if _det(di, (pi[0] - result[0], pi[1] - result[1])) > distance:
            proj = []
            for j in range(i):
                pj, dj = lines[j]
                det = _det(di, dj)
                if abs(det) <= EPS:
                    if di[0] * dj[0] + di[1] * dj[1] > 0.0:
                        continue
                    point = (0.5 * (pi[0] + pj[0]), 0.5 * (pi[1] + pj[1]))
                else:
                    t = _det(dj, (pi[0] - pj[0], pi[1] - pj[1])) / det
                    point = (pi[0] + t * di[0], pi[1] + t * di[1])
                dx, dy = dj[0] - di[0], dj[1] - di[1]
                n = math.hypot(dx, dy)
                proj.append((point, (dx / n, dy / n)))
            fail, new = _lp2(proj, radius, (-di[1], di[0]), True)
            if fail >= len(proj):
                result = new
            distance = _det(di, (pi[0] - result[0], pi[1] - result[1]))
    return result


def solve_orca(lines, v_pref, max_speed) -> tuple[float, float]:
    """Velocity closest to ``v_pref`` within ``max_speed`` satisfying the half-planes
    (the 3-D program minimises the worst violation when they are infeasible)."""
    fail, result = _lp2(lines, max_speed, tuple(v_pref), False)
    if fail < len(lines):
        result = _lp3(lines, fail, max_speed, result)
    return result


class ORCAPlanner:
    """The robot runs ORCA against ``agents`` and nearby LiDAR hits, toward the subgoal."""

    name = "orca"
    obs_keys: tuple[str, ...] = ("goal", "velocity", "ranges", "agents")

    def __init__(self, config: ORCAConfig | None = None):
        self.config = config or ORCAConfig()
        from drlth.planners.dwa import Footprint, footprint_perimeter

        self._body = Footprint(
            footprint_perimeter(self.config.road_margin_m), HALF_LENGTH, HALF_WIDTH
        )

    def reset(self, seed: int | None = None) -> None:
        """No internal state."""

    def holonomic_velocity(self, obs: dict[str, np.ndarray]) -> tuple[float, float]:
        """The ORCA velocity (vx, vy) [m/s] in the robot frame."""
        require(obs, self.obs_keys, self.name)
        cfg = self.config
        g = goal_xy(obs)
        dist = float(np.hypot(*g))
        speed = cfg.v_pref * min(1.0, dist / cfg.slow_radius_m)
        pref = (g[0] / dist * speed, g[1] / dist * speed) if dist > 1e-6 else (0.0, 0.0)
        v0, _ = velocity(obs)
        v_self = (v0, 0.0)
        lines = []
        static = [(lidar_points(obs["ranges"]), cfg.max_lidar_points, cfg.lidar_dist_m)]
        if cfg.use_bev and "bev" in obs:
            off = offroad_points(known_offroad(obs["bev"], obs["ranges"]))
            static.append((off, cfg.max_offroad_points, cfg.offroad_dist_m))
        for pts, n_max, d_max in static:
            if not pts.shape[0]:
                continue
            d = np.hypot(pts[:, 0], pts[:, 1])
            for k in np.argsort(d)[:n_max]:
                if d[k] > d_max:
                    break
                lines.append(
                    orca_line(
                        pts[k],
                        v_self,
                        cfg.radius_m + cfg.lidar_point_radius_m,
                        cfg.tau_obst_s,
                        cfg.dt,
                        v_self,
                        1.0,
                    )
                )
        ag = moving_discs(obs["agents"])
        if ag.shape[0]:
            d = np.hypot(ag[:, 0], ag[:, 1])
            for k in np.argsort(d)[: cfg.max_neighbors]:
                if d[k] > cfg.neighbor_dist_m:
                    break
                resp = cfg.ped_responsibility if int(round(ag[k, 5])) == 1 else 1.0
                v_rel = (v_self[0] - ag[k, 2], v_self[1] - ag[k, 3])
                lines.append(
                    orca_line(
                        ag[k, :2], v_rel, cfg.radius_m + ag[k, 4], cfg.tau_s, cfg.dt, v_self, resp
                    )
                )
        return solve_orca(lines, pref, min(cfg.v_pref, V_MAX))

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """(2,) float32 [v, w]: the ORCA velocity turned into a unicycle command.

        Road guard (with ``bev``): the first of (v, w), (v/2, w), ..., (v/16, w),
        (0, w), (0, w/2), (0, 0) whose footprint stays off the known off-road
        cells for ``road_guard_s`` (else the stop); the unicycle otherwise cuts
        across the kerb while it turns, or sweeps it with a corner turning in place.
        """
        ux, uy = self.holonomic_velocity(obs)
        speed = math.hypot(ux, uy)
        if speed < 1e-6:
            return clip_action(0.0, 0.0)
        theta = math.atan2(uy, ux)
        w = theta / self.config.turn_time_s
        v = speed * math.cos(theta) if abs(theta) < math.pi / 2 else 0.0
        cfg = self.config
        if cfg.use_bev and "bev" in obs and v > 0.0 and cfg.road_guard_s > 0:
            from drlth.planners.dwa import RoadCheck, rollout_checks

            off = known_offroad(obs["bev"], obs["ranges"])
            wc = min(max(w, -1.0), 1.0)
            times = np.linspace(0.1, cfg.road_guard_s, max(2, int(round(cfg.road_guard_s / 0.1))))
            cv = np.array([v * 0.5**k for k in range(5)] + [0.0, 0.0, 0.0])
            cw = np.array([wc] * 6 + [0.5 * wc, 0.0])
            _, _, off_k = rollout_checks(
                cv,
                cw,
                times,
                np.zeros((0, 2)),
                np.zeros((0, 6)),
                self._body,
                RoadCheck(off, 30.0 / off.shape[0]),
                0.0,
            )
            ok = np.nonzero(off_k >= times.shape[0])[0]
            k = int(ok[0]) if ok.size else len(cv) - 1
            v, w = float(cv[k]), float(cw[k])
        return clip_action(v, w)
