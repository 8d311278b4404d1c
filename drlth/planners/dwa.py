"""Dynamic window approach (DWA), as in the ROS ``dwa_local_planner``.

Each control step:

1. the dynamic window: v in [v0 - a_v T, v0 + a_v T], w in [w0 - a_w T,
   w0 + a_w T] intersected with the action bounds (T = ``window_s``, the time
   the command is held before the next decision);
2. sample (v, w) on a grid inside it, roll each out at constant (v, w) for
   ``horizon_s`` (closed-form unicycle arcs);
3. reject rollouts whose 2.2 m x 1.5 m footprint comes within ``margin_m`` of a
   LiDAR hit (``ranges``) or of an agent (``agents``, moved at constant
   velocity along the rollout);
4. score the rest: heading to the subgoal at the end of the rollout, progress
   toward it, clearance, speed; take the best. With none admissible, brake
   as hard as the window allows and turn toward the freest rollout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drlth.planners.base import (
    HALF_LENGTH,
    HALF_WIDTH,
    V_MAX,
    V_MIN,
    W_MAX,
    W_MIN,
    clip_action,
    goal_xy,
    lidar_points,
    require,
    valid_agents,
    velocity,
)


@dataclass(frozen=True)
class DWAConfig:
    """Parameters of :class:`DWAPlanner` (tuned on Town02 Task 1, see docs/EVALUATION.md)."""

    acc_v: float = 1.5  #: linear acceleration limit [m/s^2]
    acc_w: float = 3.0  #: angular acceleration limit [rad/s^2]
    window_s: float = 0.2  #: time over which the window is reachable [s]
    n_v: int = 7  #: linear samples in the window
    n_w: int = 15  #: angular samples in the window
    horizon_s: float = 2.0  #: rollout length [s]
    rollout_dt: float = 0.2  #: rollout step [s]
    margin_m: float = 0.15  #: minimum footprint clearance of an admissible rollout [m]
    ped_margin_m: float = 0.3  #: extra comfort clearance for pedestrians in the score [m]
    clearance_cap_m: float = 2.0  #: clearance above this scores as free [m]
    w_heading: float = 1.0  #: weight of the end-heading term
    w_progress: float = 1.5  #: weight of the progress term
    w_clearance: float = 0.6  #: weight of the clearance term
    w_speed: float = 0.4  #: weight of the speed term
    lidar_stride: int = 2  #: use every n-th LiDAR beam


def footprint_distance(px, py, pose_x, pose_y, pose_yaw) -> np.ndarray:
    """Distance [m] from points to the robot footprint at poses (0 inside); broadcasts.

    :param px, py: point coordinates [...].
    :param pose_x, pose_y, pose_yaw: poses of the box centre [...].
    """
    dx = px - pose_x
    dy = py - pose_y
    c, s = np.cos(pose_yaw), np.sin(pose_yaw)
    lx = np.abs(c * dx + s * dy) - HALF_LENGTH
    ly = np.abs(-s * dx + c * dy) - HALF_WIDTH
    return np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))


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


class DWAPlanner:
    """ROS-style dynamic window local planner following the route's subgoals."""

    name = "dwa"
    obs_keys: tuple[str, ...] = ("goal", "velocity", "ranges", "agents")

    def __init__(self, config: DWAConfig | None = None):
        self.config = config or DWAConfig()

    def reset(self, seed: int | None = None) -> None:
        """No internal state."""

    def _samples(self, v0: float, w0: float) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        v_lo = max(V_MIN, v0 - cfg.acc_v * cfg.window_s)
        v_hi = min(V_MAX, v0 + cfg.acc_v * cfg.window_s)
        w_lo = max(W_MIN, w0 - cfg.acc_w * cfg.window_s)
        w_hi = min(W_MAX, w0 + cfg.acc_w * cfg.window_s)
        vs = np.linspace(v_lo, v_hi, cfg.n_v)
        ws = np.unique(np.concatenate([np.linspace(w_lo, w_hi, cfg.n_w), [0.0]]))
        ws = ws[(ws >= w_lo) & (ws <= w_hi)]
        vv, ww = np.meshgrid(vs, ws, indexing="ij")
        return vv.ravel(), ww.ravel()

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """(2,) float32 [v, w]: the best admissible sample of the dynamic window."""
        require(obs, self.obs_keys, self.name)
        cfg = self.config
        g = goal_xy(obs)
        v0, w0 = velocity(obs)
        vs, ws = self._samples(v0, w0)  # [S]
        times = np.arange(1, int(round(cfg.horizon_s / cfg.rollout_dt)) + 1) * cfg.rollout_dt
        x, y, yaw = unicycle_rollout(vs, ws, times)  # [S, K]

        # Clearance to LiDAR hits (static) and to agents (constant velocity).
        clear = np.full(vs.shape, np.inf)  # [S]
        score_clear = np.full(vs.shape, np.inf)
        pts = lidar_points(obs["ranges"], stride=cfg.lidar_stride)  # [N, 2]
        if pts.shape[0]:
            d = footprint_distance(
                pts[None, None, :, 0],
                pts[None, None, :, 1],
                x[..., None],
                y[..., None],
                yaw[..., None],
            )  # [S, K, N]
            dmin = d.min(axis=(1, 2))
            clear = np.minimum(clear, dmin)
            score_clear = np.minimum(score_clear, dmin)
        ag = valid_agents(obs["agents"])  # [M, 7]
        if ag.shape[0]:
            ax = ag[None, :, 0] + ag[None, :, 2] * times[:, None]  # [K, M]
            ay = ag[None, :, 1] + ag[None, :, 3] * times[:, None]
            d = (
                footprint_distance(ax[None], ay[None], x[..., None], y[..., None], yaw[..., None])
                - ag[None, None, :, 4]
            )  # [S, K, M]
            clear = np.minimum(clear, d.min(axis=(1, 2)))
            extra = np.where(ag[:, 5] == 1, cfg.ped_margin_m, 0.0)
            score_clear = np.minimum(score_clear, (d - extra).min(axis=(1, 2)))

        # Scores.
        ex, ey, eyaw = x[:, -1], y[:, -1], yaw[:, -1]
        bearing = np.arctan2(g[1] - ey, g[0] - ex) - eyaw
        bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
        heading = 1.0 - np.abs(bearing) / np.pi
        d0 = float(np.hypot(g[0], g[1]))
        d_path = np.hypot(g[0] - x, g[1] - y).min(axis=1)  # closest approach on the rollout
        progress = (d0 - d_path) / (V_MAX * cfg.horizon_s)
        cl = np.clip(score_clear, 0.0, cfg.clearance_cap_m) / cfg.clearance_cap_m
        speed = vs / V_MAX
        score = (
            cfg.w_heading * heading
            + cfg.w_progress * progress
            + cfg.w_clearance * cl
            + cfg.w_speed * speed
        )
        ok = clear > cfg.margin_m
        if np.any(ok):
            i = int(np.argmax(np.where(ok, score, -np.inf)))
            return clip_action(vs[i], ws[i])
        # Nothing admissible: brake as hard as possible, steer toward the freest rollout.
        v_brake = float(vs.min())
        i = int(np.argmax(clear + 1e-3 * heading))
        return clip_action(v_brake, ws[i])
