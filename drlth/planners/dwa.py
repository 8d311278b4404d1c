"""Dynamic window approach (DWA), as in the ROS ``dwa_local_planner``.

Each control step:

1. the dynamic window: v in [v0 - a_v T, v0 + a_v T] plus one braking sample
   ``v0 - a_brake T``, w in [w0 - a_w T, w0 + a_w T], intersected with the
   action bounds (T = ``window_s``);
2. sample (v, w) on a grid inside it, roll each out at constant (v, w) for
   ``horizon_s`` (closed-form unicycle arcs);
3. check each rollout's 2.2 m x 1.5 m footprint against LiDAR hits
   (``ranges``), against moving agents (``agents`` moved at constant velocity,
   vehicles as chains of discs, see :func:`~drlth.planners.base.moving_discs`)
   and, when the observation has ``bev``, against the cells the LiDAR saw that
   are not drivable (:func:`~drlth.planners.base.known_offroad`);
4. choose the best-scoring rollout of the first non-empty tier:
   (a) clearance > ``margin_m``, pedestrian clearance > ``margin_m +
   ped_margin_m``, on the road, speed under the pedestrian speed cap;
   (b) as (a) without the pedestrian comfort margin; (c) clearance and road only;
   (d) road only, largest clearance (leaving the road ends an episode as surely
   as a contact, while an agent predicted at constant velocity may still turn
   away); (e) clearance only, latest road exit. With none, brake as hard as the
   window allows and turn toward the freest rollout.

Score = ``w_heading`` (1 - |bearing of the subgoal at the rollout end| / pi)
+ ``w_progress`` (closest approach gain / (v_max horizon)) + ``w_clearance``
min(clearance, cap) / cap + ``w_speed`` v / v_max.

Freezing: after ``stuck_s`` stopped, agents are predicted only
``stuck_agent_horizon_s`` ahead (then held in place), so that the robot creeps
on when the crowd would make way for it.

Pedestrian speed cap: with d the smallest footprint distance to a pedestrian
now, v <= ``ped_slow_v`` + (v_max - ``ped_slow_v``) min(1, d / ``ped_slow_dist_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.envs.robot import HALF_LENGTH, HALF_WIDTH, V_MAX, V_MIN, W_MAX, W_MIN, footprint_distance
from drlth.planners.base import (
    CYCLIST,
    PEDESTRIAN,
    clip_action,
    goal_xy,
    known_offroad,
    lidar_points,
    moving_discs,
    require,
    velocity,
)


@dataclass(frozen=True)
class DWAConfig:
    """Parameters of :class:`DWAPlanner` (tuned on validation seeds, see docs/EVALUATION.md)."""

    acc_v: float = 1.5  #: linear acceleration limit of the window [m/s^2]
    acc_w: float = 3.0  #: angular acceleration limit [rad/s^2]
    #: deceleration of the extra braking sample [m/s^2] (= WorldConfig.decel_v)
    brake_acc_v: float = 3.0
    window_s: float = 0.2  #: time over which the window is reachable [s]
    n_v: int = 7  #: linear samples in the window
    n_w: int = 15  #: angular samples in the window
    horizon_s: float = 2.0  #: rollout length [s]
    rollout_dt: float = 0.2  #: rollout step [s]
    margin_m: float = 0.15  #: minimum footprint clearance of an admissible rollout [m]
    ped_margin_m: float = 0.3  #: extra clearance kept from pedestrians (tier a) [m]
    ped_slow_dist_m: float = 2.0  #: full speed allowed beyond this pedestrian distance [m]
    ped_slow_v: float = 1.0  #: speed cap with a pedestrian touching the footprint [m/s]
    use_bev: bool = True  #: keep the footprint on seen drivable ground (needs ``bev``)
    offroad_margin_m: float = 0.1  #: footprint inflation for the road check [m]
    clearance_cap_m: float = 2.0  #: clearance above this scores as free [m]
    w_heading: float = 1.0  #: weight of the end-heading term
    w_progress: float = 1.5  #: weight of the progress term
    w_clearance: float = 0.6  #: weight of the clearance term
    w_speed: float = 0.4  #: weight of the speed term
    lidar_stride: int = 2  #: use every n-th LiDAR beam
    stuck_s: float = 3.0  #: stopped (v < 0.05 m/s) this long counts as stuck [s]
    stuck_agent_horizon_s: float = 0.5  #: agent prediction horizon while stuck [s]
    control_dt: float = 0.1  #: control period, to count the stopped time [s]
    #: when >= 0, LiDAR hits within a pedestrian's or cyclist's disc plus this margin are
    #: left to the disc's prediction, not kept as static points; off (< 0) by default:
    #: 0.15 m did not raise the tuning SR (docs/EVALUATION.md, tuning log) [m]
    agent_hit_margin_m: float = -1.0


def unicycle_rollout(v, w, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form poses from the origin at constant (v, w).

    :param v, w: [S] commands; ``times`` [K] [s]. Returns x, y, yaw [S, K].
    """
    v = np.asarray(v, dtype=np.float64)[:, None]
    w = np.asarray(w, dtype=np.float64)[:, None]
    tt = np.asarray(times, dtype=np.float64)[None, :]
    yaw = w * tt
    small = np.abs(w) < 1e-6
    w_safe = np.where(small, 1.0, w)
    x = np.where(small, v * tt, v / w_safe * np.sin(yaw))
    y = np.where(small, 0.0, v / w_safe * (1.0 - np.cos(yaw)))
    return x, y, yaw


def footprint_perimeter(inflate_m: float, spacing_m: float = 0.3) -> np.ndarray:
    """Points [F, 2] every <= ``spacing_m`` on the footprint outline inflated by ``inflate_m``."""
    hl, hw = HALF_LENGTH + inflate_m, HALF_WIDTH + inflate_m
    nl = max(2, int(math.ceil(2 * hl / spacing_m)) + 1)
    nw = max(2, int(math.ceil(2 * hw / spacing_m)) + 1)
    xs, ys = np.linspace(-hl, hl, nl), np.linspace(-hw, hw, nw)
    pts = [np.column_stack([xs, np.full(nl, hw)]), np.column_stack([xs, np.full(nl, -hw)])]
    pts += [np.column_stack([np.full(nw, hl), ys]), np.column_stack([np.full(nw, -hl), ys])]
    return np.unique(np.concatenate(pts), axis=0)


class Footprint(NamedTuple):
    """The robot's footprint as :func:`rollout_checks` checks it."""

    outline: np.ndarray  #: float64 [F, 2] outline samples in the body frame [m]
    half_length: float  #: [m]
    half_width: float  #: [m]


class RoadCheck(NamedTuple):
    """The off-road cells that :func:`rollout_checks` keeps the outline out of."""

    off: np.ndarray  #: bool [G, G] known off-road BEV cells (G = 0: no road check)
    cell: float  #: BEV cell side [m]


@njit(cache=True)
def rollout_checks(vs, ws, times, pts, discs, body, road, agent_horizon):
    """Clearances and road exits of S constant-(v, w) rollouts from the origin.

    :param vs, ws: float64 [S] commands; ``times`` float64 [K] rollout times [s].
    :param pts: float64 [N, 2] static points (LiDAR hits) in the robot frame [m].
    :param discs: float64 [M, 6] moving discs px, py, vx, vy, radius, class.
    :param body: :class:`Footprint`; ``road``: :class:`RoadCheck`.
    :param agent_horizon: discs move at constant velocity up to this time, then
        stay where they are [s].
    :returns: clear [S] (min footprint distance to points and discs, minus disc
        radii), ped_clear [S] (pedestrian discs only), off_k [S] (first rollout
        step whose outline touches an off-road cell, K when none).
    """
    fp, hl, hw = body.outline, body.half_length, body.half_width
    off, cell = road.off, road.cell
    S = vs.shape[0]
    K = times.shape[0]
    N = pts.shape[0]
    M = discs.shape[0]
    F = fp.shape[0]
    G = off.shape[0]
    clear = np.full(S, np.inf)
    ped_clear = np.full(S, np.inf)
    off_k = np.full(S, K, np.int64)
    for i in range(S):
        v = vs[i]
        w = ws[i]
        for k in range(K):
            t = times[k]
            yaw = w * t
            if abs(w) < 1e-6:
                x = v * t
                y = 0.0
            else:
                x = v / w * math.sin(yaw)
                y = v / w * (1.0 - math.cos(yaw))
            c = math.cos(yaw)
            s = math.sin(yaw)
            for n in range(N):
                dx = pts[n, 0] - x
                dy = pts[n, 1] - y
                lx = max(abs(c * dx + s * dy) - hl, 0.0)
                ly = max(abs(-s * dx + c * dy) - hw, 0.0)
                d = math.sqrt(lx * lx + ly * ly)
                if d < clear[i]:
                    clear[i] = d
            ta = min(t, agent_horizon)
            for m in range(M):
                dx = discs[m, 0] + discs[m, 2] * ta - x
                dy = discs[m, 1] + discs[m, 3] * ta - y
                lx = max(abs(c * dx + s * dy) - hl, 0.0)
                ly = max(abs(-s * dx + c * dy) - hw, 0.0)
                d = math.sqrt(lx * lx + ly * ly) - discs[m, 4]
                if d < clear[i]:
                    clear[i] = d
                if int(discs[m, 5]) == 1 and d < ped_clear[i]:
                    ped_clear[i] = d
            if G > 0 and off_k[i] == K:
                for f in range(F):
                    wx = x + c * fp[f, 0] - s * fp[f, 1]
                    wy = y + s * fp[f, 0] + c * fp[f, 1]
                    row = int(math.floor(G / 2 - wx / cell))
                    col = int(math.floor(G / 2 - wy / cell))
                    if 0 <= row < G and 0 <= col < G and off[row, col]:
                        off_k[i] = k
                        break
    return clear, ped_clear, off_k


def drop_agent_hits(pts: np.ndarray, discs: np.ndarray, margin_m: float) -> np.ndarray:
    """LiDAR hits [N, 2] without those on a pedestrian or cyclist disc (radius + ``margin_m``).

    Those agents are predicted by their discs; kept as static points as well, a
    pedestrian would block the place it is leaving and a waiting robot could not
    creep on after a crowd. Vehicles (their outline is not a disc) keep their hits.
    """
    if margin_m < 0 or not pts.shape[0] or not discs.shape[0]:
        return pts
    d = discs[(discs[:, 5] == PEDESTRIAN) | (discs[:, 5] == CYCLIST)]
    if not d.shape[0]:
        return pts
    dist = np.hypot(pts[:, None, 0] - d[None, :, 0], pts[:, None, 1] - d[None, :, 1])  # [N, M]
    keep = (dist - d[None, :, 4]).min(axis=1) > margin_m
    return np.ascontiguousarray(pts[keep])


class DWAPlanner:
    """ROS-style dynamic window local planner following the route's subgoals."""

    name = "dwa"
    obs_keys: tuple[str, ...] = ("goal", "velocity", "ranges", "agents")

    def __init__(self, config: DWAConfig | None = None):
        self.config = config or DWAConfig()
        self._body = Footprint(
            footprint_perimeter(self.config.offroad_margin_m), HALF_LENGTH, HALF_WIDTH
        )
        self._stopped_s = 0.0

    def reset(self, seed: int | None = None) -> None:
        """Clear the stopped-time counter."""
        self._stopped_s = 0.0

    def _samples(self, v0: float, w0: float) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        v_lo = max(V_MIN, v0 - cfg.acc_v * cfg.window_s)
        v_hi = min(V_MAX, v0 + cfg.acc_v * cfg.window_s)
        w_lo = max(W_MIN, w0 - cfg.acc_w * cfg.window_s)
        w_hi = min(W_MAX, w0 + cfg.acc_w * cfg.window_s)
        v_brake = max(V_MIN, v0 - cfg.brake_acc_v * cfg.window_s)
        vs = np.unique(np.concatenate([np.linspace(v_lo, v_hi, cfg.n_v), [v_brake]]))
        ws = np.unique(np.concatenate([np.linspace(w_lo, w_hi, cfg.n_w), [0.0]]))
        ws = ws[(ws >= w_lo) & (ws <= w_hi)]
        vv, ww = np.meshgrid(vs, ws, indexing="ij")
        return vv.ravel(), ww.ravel()

    def speed_cap(self, discs: np.ndarray) -> float:
        """Speed cap [m/s] from the nearest pedestrian's footprint distance now."""
        cfg = self.config
        ped = discs[discs[:, 5] == PEDESTRIAN] if discs.shape[0] else discs
        if not ped.shape[0] or cfg.ped_slow_dist_m <= 0:
            return V_MAX
        d = float((footprint_distance(ped[:, 0], ped[:, 1], 0.0, 0.0, 0.0) - ped[:, 4]).min())
        frac = min(1.0, max(d, 0.0) / cfg.ped_slow_dist_m)
        return cfg.ped_slow_v + (V_MAX - cfg.ped_slow_v) * frac

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """(2,) float32 [v, w]: the best admissible sample of the dynamic window."""
        require(obs, self.obs_keys, self.name)
        cfg = self.config
        g = goal_xy(obs)
        v0, w0 = velocity(obs)
        vs, ws = self._samples(v0, w0)  # [S]
        times = np.arange(1, int(round(cfg.horizon_s / cfg.rollout_dt)) + 1) * cfg.rollout_dt
        pts = lidar_points(obs["ranges"], stride=cfg.lidar_stride)  # [N, 2]
        reach = V_MAX * cfg.horizon_s + math.hypot(HALF_LENGTH, HALF_WIDTH) + cfg.clearance_cap_m
        pts = np.ascontiguousarray(pts[np.hypot(pts[:, 0], pts[:, 1]) < reach])
        discs = moving_discs(obs["agents"])  # [M, 6]
        pts = drop_agent_hits(pts, discs, cfg.agent_hit_margin_m)
        if cfg.use_bev and "bev" in obs:
            off = known_offroad(obs["bev"], obs["ranges"])
        else:
            off = np.zeros((0, 0), dtype=np.bool_)
        cell = 30.0 / max(off.shape[0], 1)
        self._stopped_s = self._stopped_s + cfg.control_dt if v0 < 0.05 else 0.0
        stuck = self._stopped_s >= cfg.stuck_s
        agent_h = cfg.stuck_agent_horizon_s if stuck else cfg.horizon_s
        clear, ped_clear, off_k = rollout_checks(
            vs, ws, times, pts, discs, self._body, RoadCheck(off, cell), agent_h,
        )  # fmt: skip
        K = times.shape[0]

        # Scores. Rollout end poses in closed form.
        x, y, yaw = unicycle_rollout(vs, ws, times)
        ex, ey, eyaw = x[:, -1], y[:, -1], yaw[:, -1]
        bearing = np.arctan2(g[1] - ey, g[0] - ex) - eyaw
        bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
        heading = 1.0 - np.abs(bearing) / np.pi
        d0 = float(np.hypot(g[0], g[1]))
        d_path = np.hypot(g[0] - x, g[1] - y).min(axis=1)  # closest approach on the rollout
        progress = (d0 - d_path) / (V_MAX * cfg.horizon_s)
        soft = np.minimum(clear, ped_clear - cfg.ped_margin_m)
        cl = np.clip(soft, 0.0, cfg.clearance_cap_m) / cfg.clearance_cap_m
        score = (
            cfg.w_heading * heading
            + cfg.w_progress * progress
            + cfg.w_clearance * cl
            + cfg.w_speed * vs / V_MAX
        )
        cap = max(self.speed_cap(discs), float(vs.min()))
        safe = clear > cfg.margin_m
        road = off_k >= K
        slow = vs <= cap + 1e-9
        comfy = ped_clear > cfg.margin_m + cfg.ped_margin_m
        for ok in (safe & road & slow & comfy, safe & road & slow, safe & road):
            if np.any(ok):
                i = int(np.argmax(np.where(ok, score, -np.inf)))
                return clip_action(vs[i], ws[i])
        if np.any(road):
            # nothing safe stays on the road: leaving it ends the episode as surely as a
            # contact, while agents predicted at constant velocity may still turn away;
            # stay on the road with the largest clearance (slowest on ties)
            i = int(np.argmax(np.where(road, clear - 1e-3 * vs, -np.inf)))
            return clip_action(vs[i], ws[i])
        if np.any(safe):
            # every rollout leaves the road: the safe one that leaves it latest
            i = int(np.argmax(np.where(safe, off_k * 10.0 + score, -np.inf)))
            return clip_action(vs[i], ws[i])
        # Nothing admissible: brake as hard as possible, steer toward the freest rollout.
        i = int(np.argmax(clear + 1e-3 * heading))
        return clip_action(float(vs.min()), ws[i])
