"""A privileged teacher for the behaviour-cloning warm start (*decision*, not in the paper).

The route follower of :mod:`drlth.planners.route` chases the subgoal 10 m ahead and cuts
the corners of right turns through the kerb (3 of its 4 failures on 20 Town02 Task 1
tuning episodes are off-road, docs/TRAINING.md). A teacher for imitation may use what the
student cannot see, as in "learning by cheating" (Chen et al., CoRL 2019): this one reads
the simulator's state directly,

- the route polyline (points every ~1 m along the lane centres), followed by pure pursuit
  on the point ``lookahead_m + lookahead_gain * v`` ahead of the robot's projection on it;
- the other agents (pedestrians, cyclists, vehicles) in the robot frame: it stops for any
  inside a corridor ahead (half width = robot half width + agent radius + margin) closer
  than the stopping distance, and slows for those a little farther.

The student (DRL-TH) only sees its usual observation (FPV, BEV, velocity, subgoal); the
teacher's actions are its labels. The teacher is not a planner of the evaluation protocol:
it needs the simulator's internals, which a deployed robot does not have.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drlth.errors import ConfigError

__all__ = ["MixedTeacher", "PrivilegedTeacher", "TeacherConfig", "make_teacher"]


@dataclass(frozen=True)
class TeacherConfig:
    """Parameters of :class:`PrivilegedTeacher`."""

    lookahead_m: float = 2.5  #: pure-pursuit distance at rest [m]
    lookahead_gain: float = 0.75  #: extra pursuit distance per m/s [s]
    v_max: float = 2.0  #: cruise speed [m/s]
    slow_exponent: float = 3.0  #: v = v_max cos(alpha)^n
    margin_m: float = 0.4  #: corridor margin beside the robot [m]
    stop_m: float = 1.5  #: free distance in front of the bumper below which it stops [m]
    slow_s: float = 2.0  #: time headway kept to agents in the corridor [s]
    predict_s: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5)  #: prediction times [s]
    pass_speed: float = 0.4  #: agents slower than this that block the path are passed [m/s]
    pass_m: float = 8.0  #: ... when closer than this [m]
    return_steps: int = 60  #: control steps on the shifted path before returning to it
    evade_s: float = 0.0
    """*Decision* (tenth session): 0 (the recipe's teacher so far) or a horizon [s] over
    which the teacher checks its command against the agents' constant-velocity motion. When
    that command would bring a pedestrian or a cyclist within ``evade_clear_m`` of
    the footprint, it takes the speed along the same path curvature (0 to ``v_max``) that
    keeps the largest clearance. One pedestrian in ten ignores the robot
    (``ped_ignore_robot_fraction``); stopping alone leaves the robot standing while one
    walks into it from the side or from behind, which 4 of the teacher's 5 pedestrian
    collisions on 30 Town07 Task 2 tuning episodes were."""
    evade_clear_m: float = 0.15  #: clearance [m] below which the command is replaced
    vehicle_lateral_m: float | None = None
    """A vehicle's half extent across the path [m] in the corridor check (None: its disc
    radius, the half diagonal, 2.44 m for the simulator's 4.5 x 1.9 m cars). *Decision*
    (tenth session): with the half diagonal, a car standing in the next lane 3.5 m to the
    side is "in the corridor", and the teacher waited behind it until the episode timed out
    (Town07 Task 2, tuning seed 990,026), while the car yielded to it."""
    subgoal_cap_m: float | None = 0.0
    """The pursuit point runs at most this far [m] along the route past the env's current
    subgoal (None: no cap, the first teacher). *Decision*: the student sees only the current
    subgoal, so a teacher that starts a turn towards a subgoal the student cannot see yet
    gives the same observation opposite labels (left and right turns average to straight);
    with the cap it turns once the subgoal has switched (docs/TRAINING.md). Measured on
    Town02 tuning seeds, 40 episodes: Task 1 40/40 with and without it, Task 2 39/40 with it
    (38/40 without)."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.evade_s <= 5.0:
            raise ConfigError(f"teacher.evade_s must be in [0, 5] s, got {self.evade_s}")
        if self.vehicle_lateral_m is not None and self.vehicle_lateral_m <= 0.0:
            raise ConfigError(
                f"teacher.vehicle_lateral_m must be > 0 or null, got {self.vehicle_lateral_m}"
            )
        if self.evade_clear_m < 0.0:
            raise ConfigError(f"teacher.evade_clear_m must be >= 0, got {self.evade_clear_m}")


class PrivilegedTeacher:
    """Batched teacher over all envs of a :class:`~drlth.envs.vector.DRLTHVectorEnv`."""

    def __init__(self, env, config: TeacherConfig | None = None):
        self.world = env.core.world
        self.config = config or TeacherConfig()
        wc = self.world.config  # the simulated robot's bounds and box
        self.v_max, self.w_max = float(wc.v_max), float(wc.w_max)
        self.half_l, self.half_w = 0.5 * wc.robot_length, 0.5 * wc.robot_width
        self._index = np.zeros(self.world.num_envs, np.int64)
        self._sub_at: list[np.ndarray | None] = [None] * self.world.num_envs
        self._route_id = [None] * self.world.num_envs
        self._offset = np.zeros(self.world.num_envs)  # lateral shift of the path [m]
        self._clear = np.zeros(self.world.num_envs, np.int64)
        from drlth.planners.dwa import Footprint, RoadCheck

        # _evade's rollouts: the bare box (no outline samples) and no road check
        self._body = Footprint(np.zeros((0, 2)), self.half_l, self.half_w)
        self._no_road = RoadCheck(np.zeros((0, 0), np.bool_), 1.0)

    def act(self) -> np.ndarray:
        """[E, 2] float32 (v, w) for the current state of every env."""
        w = self.world
        cfg = self.config
        E = w.num_envs
        out = np.zeros((E, 2), np.float32)
        agents = w.agents_robot_frame(k=32, radius=15.0)  # [E, k, 7]
        for e in range(E):
            route = w.routes[e]
            if route is None:
                continue
            if self._route_id[e] is not route:  # new episode
                self._route_id[e] = route
                self._index[e] = 0
                self._offset[e] = 0.0
                # polyline index of each subgoal (the points run every ~1 m)
                d = np.hypot(
                    route.points[None, :, 0] - route.subgoals[:, None, 0],
                    route.points[None, :, 1] - route.subgoals[:, None, 1],
                )
                self._sub_at[e] = np.argmin(d, axis=1)
            x, y, yaw = (float(c) for c in w.robot_pose[e])
            v_now = float(w.robot_v[e])
            pts = route.points
            i0 = int(self._index[e])
            hi = min(len(pts), i0 + 40)
            d2 = (pts[i0:hi, 0] - x) ** 2 + (pts[i0:hi, 1] - y) ** 2
            i = i0 + int(np.argmin(d2))
            self._index[e] = i
            step = max(1, int(round(cfg.lookahead_m + cfg.lookahead_gain * max(v_now, 0.0))))
            j = min(len(pts) - 1, i + step)
            if cfg.subgoal_cap_m is not None:
                g = min(int(w.subgoal_index[e]), len(route.subgoals) - 1)
                j = min(j, int(self._sub_at[e][g]) + int(round(cfg.subgoal_cap_m)))
                j = max(j, min(len(pts) - 1, i + 1))
            ry = route.yaw[j]
            off = self._offset[e]
            dx = pts[j, 0] - np.sin(ry) * off - x
            dy = pts[j, 1] + np.cos(ry) * off - y
            c, s = np.cos(yaw), np.sin(yaw)
            gx, gy = c * dx + s * dy, -s * dx + c * dy
            dist = max(np.hypot(gx, gy), 1e-3)
            alpha = np.arctan2(gy, gx)
            if abs(alpha) > 1.2:
                out[e] = (0.1, np.copysign(self.w_max, alpha))
                continue
            kappa = 2.0 * np.sin(alpha) / max(dist, 1.0)
            v = min(cfg.v_max, self.v_max) * np.cos(alpha) ** cfg.slow_exponent
            # lateral position of the path (robot frame, near the robot) for the corridor
            lane_y = off * np.cos(ry - yaw)
            # agents in the corridor ahead (statics are placed clear of the route)
            a = agents[e]
            ok = (a[:, 6] > 0) & (a[:, 5] < 3.5) & (a[:, 0] > 0.0)
            if np.any(ok):
                r = a[ok, 4]
                r_lat = r
                if cfg.vehicle_lateral_m is not None:
                    r_lat = np.where(a[ok, 5] == 3.0, np.minimum(r, cfg.vehicle_lateral_m), r)
                # constant-velocity prediction over the next seconds, robot moving at v
                tau = np.asarray(cfg.predict_s)[:, None]  # [T, 1]
                px = a[ok, 0][None] + a[ok, 2][None] * tau - v * tau
                py = a[ok, 1][None] + a[ok, 3][None] * tau
                inside = (np.abs(py - lane_y) < self.half_w + r_lat + cfg.margin_m) & (
                    px > -self.half_l
                )
                # pass slow agents (standing pedestrians) that block the path
                spd = np.hypot(a[ok, 2], a[ok, 3])
                block = inside[0] & (spd < cfg.pass_speed) & (a[ok, 0] < cfg.pass_m)
                if np.any(block) and abs(off) < 1e-6:
                    k = int(np.argmin(np.where(block, a[ok, 0], np.inf)))
                    need = self.half_w + r[k] + cfg.margin_m + 0.3
                    # pass on the left (overtaking side) unless the agent is left of the path
                    self._offset[e] = (
                        (a[ok, 1][k] + need) if a[ok, 1][k] <= 0.3 else (a[ok, 1][k] - need)
                    )
                    self._offset[e] = float(np.clip(self._offset[e], -2.5, 3.5))
                    self._clear[e] = 0
                if np.any(inside):
                    gap = float(np.min(np.where(inside, px - r, np.inf))) - self.half_l
                    if gap < cfg.stop_m:
                        v = 0.0
                    else:
                        v = min(v, (gap - cfg.stop_m) / cfg.slow_s)
            if abs(self._offset[e]) > 0:
                self._clear[e] += 1
                if self._clear[e] > cfg.return_steps:
                    self._offset[e] = 0.0
            if abs(kappa) * v > self.w_max:
                v = self.w_max / abs(kappa)
            if cfg.evade_s > 0.0:
                v = self._evade(agents[e], v, kappa)
            wcmd = v * kappa
            out[e] = (np.clip(v, 0.0, self.v_max), np.clip(wcmd, -self.w_max, self.w_max))
        return out

    def _evade(self, agents: np.ndarray, v: float, kappa: float) -> float:
        """The speed along curvature ``kappa`` that keeps clear of the moving agents over
        ``evade_s`` (``v`` itself when it keeps ``evade_clear_m``; see :class:`TeacherConfig`).

        :param agents: [k, 7] of ``agents_robot_frame`` (px, py, vx, vy, radius, class, valid).
        """
        from drlth.planners.dwa import rollout_checks

        cfg = self.config
        # pedestrians and cyclists (a vehicle's disc, its half diagonal, is too coarse here)
        a = agents[(agents[:, 6] > 0) & (agents[:, 5] < 2.5)]
        if not a.shape[0]:
            return v
        # agents that cannot reach the footprint within the horizon do not matter
        reach = np.hypot(a[:, 0], a[:, 1]) - a[:, 4] - np.hypot(self.half_l, self.half_w)
        a = a[reach < (np.hypot(a[:, 2], a[:, 3]) + self.v_max) * cfg.evade_s]
        if not a.shape[0]:
            return v
        v_max = min(cfg.v_max, self.v_max)
        speeds = np.concatenate([[v], np.linspace(0.0, v_max, 9)])
        if abs(kappa) > 1e-9:
            speeds = np.minimum(speeds, self.w_max / abs(kappa))
        times = np.arange(1, int(round(cfg.evade_s / 0.1)) + 1) * 0.1
        clear, _, _ = rollout_checks(
            speeds, speeds * kappa, times, np.zeros((0, 2)), a[:, :6].astype(np.float64),
            self._body, self._no_road, cfg.evade_s,
        )  # fmt: skip
        if clear[0] >= cfg.evade_clear_m:
            return v
        # the largest clearance; among those within 5 cm of it, the speed nearest to v
        best = clear.max()
        near = np.flatnonzero(clear >= best - 0.05)
        return float(speeds[near[np.argmin(np.abs(speeds[near] - v))]])


class MixedTeacher:
    """One teacher per part of a :class:`~drlth.rl.mixed.MixedVecEnv`, actions concatenated."""

    def __init__(self, teachers: list) -> None:
        self.teachers = list(teachers)

    def act(self) -> np.ndarray:
        """[E, 2] float32 over all parts, in the mixed env's order."""
        return np.concatenate([np.asarray(t.act(), np.float32) for t in self.teachers])


def make_teacher(env, config: TeacherConfig | None = None):
    """The privileged teacher of a DRL-TH VectorEnv or of a MixedVecEnv of them."""
    parts = getattr(env, "parts", None)
    if parts is not None:
        return MixedTeacher([make_teacher(p, config) for p in parts])
    if not hasattr(env, "core"):
        raise TypeError(
            f"{type(env).__name__} has no simulator state (env.core) for the privileged teacher"
        )
    return PrivilegedTeacher(env, config)
