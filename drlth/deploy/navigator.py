"""The robot runtime: timestamped sensors in, a safe (v, w) command with a status out.

No ROS here (:mod:`drlth.deploy.ros2` is the thin adapter). One control tick:

1. the watchdog (:mod:`.watchdog`): a missing, stale or invalid input, a standing
   exception or a stalled loop -> zero and ``State.ERROR``, with the reasons;
2. the goal in the robot frame (distance, cos, sin of the bearing: the env's ``goal``)
   from the odometry pose and the current subgoal of the goal or route;
3. once per policy period (``policy.period_s``), learned perception when the robot has it
   (``policy.perception: learned``: ERFNet on the newest camera image, the BEV network on
   the newest point cloud, :mod:`.perception`), then the policy on the newest FPV and BEV
   frame, the odometry's (v, w) and the goal; its incremental cache holds the frame
   embeddings of the last 6 periods (the training's history). Between policy ticks the
   last policy command is held. After any error the history restarts (padded with the
   first frame, as at an episode start), since its frames no longer sit one period apart;
4. the safety layer (:mod:`.safety`) on the newest LiDAR points, then the limits.

Inputs that are malformed (shape, dtype, non-finite, out-of-order stamps) are refused
and leave a fault on their source, so the command is zero until valid data returns;
nothing here raises on bad sensor data, and the command is never NaN.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from drlth.deploy.config import RobotConfig
from drlth.deploy.safety import (
    TIME_EPS,
    SafetyLayer,
    cloud_to_base,
    cloud_to_points,
    scan_to_points,
)
from drlth.deploy.types import (
    BevMap,
    CameraImage,
    Command,
    FpvMask,
    Goal,
    Odometry,
    PointCloud,
    Route,
    Scan,
    State,
)
from drlth.deploy.watchdog import Watchdog
from drlth.errors import ConfigError


class PolicyBackend(Protocol):
    """What the Navigator runs: one incremental step of a DRL-TH-family policy."""

    def reset(self) -> None: ...

    def step(
        self, fpv: np.ndarray, bev: np.ndarray, velocity: np.ndarray, goal: np.ndarray, first: bool
    ) -> tuple[float, float]: ...


class OnnxPolicy:
    """An exported policy (``drlth export``) in ONNX Runtime at batch 1; the action mean
    clipped to the bounds, as ``drlth eval`` acts.

    :param path: the ``.onnx`` file (or its bytes).
    """

    def __init__(
        self,
        path,
        v_max: float = 2.0,
        w_max: float = 1.0,
        threads: int = 1,
        providers: tuple[str, ...] = ("cpu",),
        engine_cache: str | None = None,
    ) -> None:
        from drlth.deploy.runtime import OnnxActor, session_providers

        self.actor = OnnxActor(
            path, num_envs=1, threads=threads, providers=session_providers(providers, engine_cache)
        )
        self.providers = self.actor.session.get_providers()
        self.low = np.array([0.0, -w_max], np.float32)
        self.high = np.array([v_max, w_max], np.float32)

    def reset(self) -> None:
        self.actor.reset()

    def step(self, fpv, bev, velocity, goal, first: bool) -> tuple[float, float]:
        mean, _ = self.actor.step(
            fpv[None], bev[None], velocity[None], goal[None], np.array([first])
        )
        a = np.clip(mean[0], self.low, self.high)
        return float(a[0]), float(a[1])


def _mask(arr, shape, what: str) -> np.ndarray:
    a = np.asarray(arr)
    if a.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {a.shape}")
    if a.dtype != np.uint8:
        if not np.isfinite(a).all():
            raise ValueError(f"{what} holds NaN or inf")
        if not np.isin(a, (0, 1)).all():
            raise ValueError(f"{what} must hold 0/1 values")
        a = a.astype(np.uint8)
    elif a.max(initial=0) > 1:
        raise ValueError(f"{what} must hold 0/1 values, got a maximum of {int(a.max())}")
    return a


def _subgoals(points: np.ndarray, spacing: float, max_deviation: float | None = None) -> np.ndarray:
    """Points every ``spacing`` metres along a polyline [P, 2], the last one its end; with
    ``max_deviation``, more in curves, by the simulator's rule
    (:func:`drlth.sim.scenario.curve_subgoals`, on the polyline sampled every 0.5 m)."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    marks = np.arange(spacing, s[-1], spacing)
    if len(marks) and s[-1] - marks[-1] <= 1e-6:
        marks = marks[:-1]
    marks = np.concatenate([marks, s[-1:]])
    if max_deviation is not None and s[-1] > 0:
        from drlth.sim.scenario import curve_subgoals  # numpy only; drlth.sim imports numba

        t = np.union1d(np.arange(0.0, s[-1], 0.5), s)
        dense = np.stack([np.interp(t, s, points[:, 0]), np.interp(t, s, points[:, 1])], axis=1)
        marks = curve_subgoals(dense, t, marks, max_deviation)
    out = np.stack([np.interp(marks, s, points[:, 0]), np.interp(marks, s, points[:, 1])], axis=1)
    out[-1] = points[-1]
    return out


class Navigator:
    """Sensor-to-command runtime of a trained policy (see the module docstring).

    :param robot: the robot description (:func:`drlth.deploy.config.load_robot`).
    :param policy: the policy backend; ``None`` builds an :class:`OnnxPolicy` from
        ``robot.policy.onnx``.
    :param erfnet: camera image [H, W, 3] uint8 -> FPV mask [84, 84]; ``None`` builds
        :class:`~drlth.deploy.perception.OnnxErfnet` from ``robot.policy.erfnet`` when set.
    :param bevnet: ``(points [N, 3] base frame, intensity [N] or None)`` -> BEV map
        [64, 64]; ``None`` builds :class:`~drlth.deploy.perception.OnnxBevnet` from
        ``robot.policy.bevnet`` when set.
    """

    def __init__(
        self,
        robot: RobotConfig,
        policy: PolicyBackend | None = None,
        erfnet=None,
        bevnet=None,
    ) -> None:
        self.robot = robot
        pc = robot.policy
        if pc.perception == "learned":
            from drlth.deploy.perception import OnnxBevnet, OnnxErfnet

            if erfnet is None and pc.erfnet is not None:
                erfnet = OnnxErfnet(pc.erfnet, pc.threads)
            if bevnet is None and pc.bevnet is not None:
                bevnet = OnnxBevnet(pc.bevnet, pc.threads)
        self.erfnet, self.bevnet = erfnet, bevnet
        if policy is None:
            pc = robot.policy
            if pc.onnx is None:
                raise ConfigError("policy.onnx is not set: give the robot YAML an exported model")
            policy = OnnxPolicy(
                pc.onnx,
                robot.limits.v_max,
                robot.limits.w_max,
                pc.threads,
                pc.providers,
                pc.engine_cache,
            )
        self.policy = policy
        self.period = robot.policy.period_s
        self.safety = SafetyLayer(robot)
        required = ("fpv", "bev", "odom", "goal") + (("scan",) if robot.safety.enabled else ())
        self.watchdog = Watchdog(robot.timeouts, required)
        self.reset()

    def reset(self) -> None:
        """Forget every input, the history, the goal and the last command."""
        self.watchdog.reset()
        self.safety.reset()
        self.policy.reset()
        self.fpv = self.bev = None
        self.camera: np.ndarray | None = None  # newest image, before ERFNet
        self.cloud: tuple[np.ndarray, np.ndarray | None] | None = None  # before the BEV net
        self.odom: Odometry | None = None
        self.subgoals = np.zeros((0, 2))
        self.subgoal_index = 0
        self.restart_history = True
        self.last_policy_t = -math.inf
        self.policy_cmd = (0.0, 0.0)
        self.last: Command | None = None

    # ------------------------------------------------------------------ inputs

    def _accept(self, source: str, stamp: float) -> bool:
        if not math.isfinite(stamp):
            self.watchdog.fault(source, f"non-finite stamp {stamp}")
            return False
        prev = self.watchdog.stamps.get(source)
        if prev is not None and stamp < prev:
            self.watchdog.fault(source, f"out-of-order stamp {stamp:.6f} < {prev:.6f}")
            return False
        return True

    def update(self, msg) -> bool:
        """Take one input message; returns False (and leaves a fault) when it is refused."""
        handler = self._HANDLERS.get(type(msg))
        if handler is None:
            raise ConfigError(f"the Navigator takes no input of type {type(msg).__name__}")
        source = handler[0]
        if not self._accept(source, msg.stamp):
            return False
        try:
            handler[1](self, msg)
        except ValueError as exc:
            self.watchdog.fault(source, str(exc))
            return False
        except Exception as exc:  # malformed beyond the checks: a fault, never a crash
            self.watchdog.fault(source, f"unreadable message ({type(exc).__name__}: {exc})")
            return False
        self.watchdog.seen(source, msg.stamp)
        if source == "scan" and isinstance(msg, PointCloud) and self.bevnet is not None:
            self.watchdog.seen("bev", msg.stamp)  # the cloud is the BEV's source too
        return True

    def fault(self, source: str, reason: str) -> None:
        """A message of ``source`` (``fpv``, ``bev``, ``scan``, ``odom``, ``goal``) that could
        not even be converted (e.g. a malformed ROS message): zero until valid data returns."""
        self.watchdog.fault(source, reason)

    def _fpv(self, m: FpvMask) -> None:
        if self.erfnet is not None:
            raise ValueError("this robot makes its FPV mask from camera images (policy.erfnet)")
        self.fpv = _mask(m.mask, (84, 84), "fpv mask")

    def _camera(self, m: CameraImage) -> None:
        if self.erfnet is None:
            raise ValueError(
                "camera images need learned perception: set policy.perception: learned and "
                "policy.erfnet in the robot YAML, or publish FPV masks (topics.fpv_mask)"
            )
        a = np.asarray(m.image)
        if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8 or min(a.shape[:2]) < 1:
            raise ValueError(f"camera image must be [H, W, 3] uint8, got {a.shape} {a.dtype}")
        self.camera, self.fpv = a, None  # ERFNet runs at the next policy tick

    def _bev(self, m: BevMap) -> None:
        if self.bevnet is not None:
            raise ValueError("this robot makes its BEV map from point clouds (policy.bevnet)")
        self.bev = _mask(m.grid, (64, 64), "bev map")

    def _scan(self, m: Scan) -> None:
        for k in ("angle_min", "angle_increment", "range_min", "range_max"):
            if not math.isfinite(getattr(m, k)):
                raise ValueError(f"scan {k} is not finite")
        r = np.asarray(m.ranges, np.float64)
        if r.ndim != 1 or r.size == 0:
            raise ValueError(f"scan ranges must be a non-empty vector, got shape {r.shape}")
        if np.isnan(r).any():  # +inf is a legal "no return"; NaN is a broken driver
            raise ValueError("scan ranges hold NaN")
        ext = self.robot.extrinsics.lidar
        rmin = max(m.range_min, self.robot.safety.min_range_m)
        pts = scan_to_points(r, m.angle_min, m.angle_increment, rmin, m.range_max, ext)
        self.safety.update_points(m.stamp, pts)

    def _cloud(self, m: PointCloud) -> None:
        p = np.asarray(m.points, np.float64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"point cloud must be [N, 3], got shape {p.shape}")
        if self.bevnet is not None:
            keep = np.isfinite(p).all(axis=1)  # a dropped return is NaN in PointCloud2
            inten = None if m.intensity is None else np.asarray(m.intensity, np.float64)
            if inten is not None:
                if inten.shape != (len(p),):
                    raise ValueError(f"intensity must be [{len(p)}], got shape {inten.shape}")
                keep &= np.isfinite(inten)
                inten = inten[keep]
            ext = self.robot.extrinsics.lidar
            base = cloud_to_base(p[keep], ext)
            h = self.robot.policy.bevnet_lidar_height_m
            base[:, 2] -= ext.z if h is None else h  # the training LiDAR's frame
            self.cloud, self.bev = (base, inten), None  # the BEV net runs at the policy tick
        sc = self.robot.safety
        pts = cloud_to_points(
            p, self.robot.extrinsics.lidar, sc.min_range_m, sc.min_height_m, sc.max_height_m
        )
        self.safety.update_points(m.stamp, pts)

    def _odom(self, m: Odometry) -> None:
        vals = (m.x, m.y, m.yaw, m.v, m.w)
        if not all(math.isfinite(float(v)) for v in vals):
            raise ValueError(f"odometry holds NaN or inf: {vals}")
        self.odom = m

    def _goal(self, m: Goal) -> None:
        if not (math.isfinite(m.x) and math.isfinite(m.y)):
            raise ValueError("goal holds NaN or inf")
        new = np.array([[float(m.x), float(m.y)]])
        if not (len(self.subgoals) == 1 and np.array_equal(self.subgoals, new)):
            self.subgoals, self.subgoal_index = new, 0

    def _route(self, m: Route) -> None:
        p = np.asarray(m.points, np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 1 or not np.isfinite(p).all():
            raise ValueError(f"route must be finite points [P, 2], got shape {p.shape}")
        self.subgoals = (
            _subgoals(p, self.robot.goal.subgoal_spacing_m, self.robot.goal.subgoal_max_deviation_m)
            if len(p) > 1
            else p
        )
        self.subgoal_index = 0

    _HANDLERS = {
        FpvMask: ("fpv", _fpv),
        CameraImage: ("fpv", _camera),
        BevMap: ("bev", _bev),
        Scan: ("scan", _scan),
        PointCloud: ("scan", _cloud),
        Odometry: ("odom", _odom),
        Goal: ("goal", _goal),
        Route: ("goal", _route),
    }

    # ------------------------------------------------------------------ control

    def goal_robot(self) -> tuple[np.ndarray, bool]:
        """The current subgoal as (distance, cos, sin of the bearing) float32 [3] in the robot
        frame, advancing along the route; and whether the final goal is reached."""
        o, g = self.odom, self.robot.goal
        while True:
            tx, ty = self.subgoals[self.subgoal_index]
            dx, dy = tx - o.x, ty - o.y
            d = math.hypot(dx, dy)
            last = self.subgoal_index == len(self.subgoals) - 1
            if last or d >= g.subgoal_reach_m:
                break
            self.subgoal_index += 1
        bearing = math.atan2(dy, dx) - o.yaw
        goal = np.array([d, math.cos(bearing), math.sin(bearing)], np.float64).astype(np.float32)
        return goal, last and d < g.goal_reach_m

    def _zero(self, now: float, state: State, reasons) -> Command:
        self.restart_history = self.restart_history or state is State.ERROR
        self.last = Command(now, 0.0, 0.0, state, tuple(reasons))
        return self.last

    def step(self, now: float) -> Command:
        """One control tick at time ``now`` [s]: the command to send (never NaN, never an
        exception: anything unexpected is zero with ``State.ERROR``)."""
        if not math.isfinite(now):
            stamp = 0.0 if self.last is None else self.last.stamp
            return self._zero(stamp, State.ERROR, [f"clock: non-finite time {now}"])
        if now < self.watchdog.last_tick - TIME_EPS:
            # the clock jumped back (a restarted simulation, a looped bag): every stamp held
            # is from the future now. Start over from the inputs that come next; keep the goal.
            back = self.watchdog.last_tick - now
            subgoals, index = self.subgoals, self.subgoal_index
            self.reset()
            self.subgoals, self.subgoal_index = subgoals, index
            if len(subgoals):
                self.watchdog.seen("goal", now)
            self.watchdog.tick(now)
            return self._zero(now, State.ERROR, [f"clock: jumped back {back:.3f} s; restarted"])
        try:
            return self._step(float(now))
        except Exception as exc:
            return self._zero(now, State.ERROR, [f"internal: {type(exc).__name__}: {exc}"])

    def _step(self, now: float) -> Command:
        gap = self.watchdog.tick(now)
        if gap > self.robot.timeouts.loop_s + TIME_EPS and math.isfinite(gap):
            # the loop did not run for a while: the history's frames are not one period
            # apart any more; this tick is an error, the next valid one restarts the history
            return self._zero(now, State.ERROR, [f"loop: stalled ({gap:.3f} s between ticks)"])
        reasons = self.watchdog.check(now)
        if reasons:
            return self._zero(now, State.ERROR, reasons)
        goal, arrived = self.goal_robot()
        if arrived:
            return self._zero(now, State.ARRIVED, ["goal reached"])
        if self.restart_history or now - self.last_policy_t >= 0.75 * self.period:
            o = self.odom
            velocity = np.array([o.v, o.w], np.float32)
            try:
                self._perceive()
                v, w = self.policy.step(self.fpv, self.bev, velocity, goal, self.restart_history)
                v, w = float(v), float(w)
            except Exception as exc:  # any failure of perception or policy must stop the robot;
                # the next tick tries again (with a restarted history)
                return self._zero(now, State.ERROR, [f"policy: {type(exc).__name__}: {exc}"])
            if not (math.isfinite(v) and math.isfinite(w)):
                return self._zero(now, State.ERROR, [f"policy: non-finite command ({v}, {w})"])
            self.policy_cmd = (v, w)
            self.last_policy_t = now
            self.restart_history = False
        v, w = self.policy_cmd
        res = self.safety.filter(now, v, w)
        lim = self.robot.limits
        v_out = float(np.clip(res.v, -lim.v_max, lim.v_max))
        w_out = float(np.clip(res.w, -lim.w_max, lim.w_max))
        if res.action in ("stop", "hold", "stale", "nonfinite") or (
            res.action == "approach" and v_out == 0.0 and w_out == 0.0
        ):
            state = State.STOPPED
        elif res.action in ("slowdown", "limit", "approach"):
            state = State.LIMITED
        else:
            state = State.OK
        why = () if res.action == "none" else (f"safety: {res.action} {res.zone}".strip(),)
        self.last = Command(now, v_out, w_out, state, why, policy=(v, w))
        return self.last

    def _perceive(self) -> None:
        """Masks of the newest camera image and cloud (once each), by the learned networks."""
        if self.erfnet is not None and self.fpv is None:
            self.fpv = _mask(self.erfnet(self.camera), (84, 84), "ERFNet's FPV mask")
        if self.bevnet is not None and self.bev is None:
            self.bev = _mask(self.bevnet(*self.cloud), (64, 64), "the BEV network's map")

    def command_for_publish(self, now: float) -> Command:
        """The command a publisher timer should send at ``now``: the last one, or zero when
        it is older than ``timeouts.cmd_s`` (the control loop stalled or died)."""
        last = self.last
        if last is None:
            return Command(now, 0.0, 0.0, State.ERROR, ("loop: no command yet",))
        age = now - last.stamp
        if age > self.robot.timeouts.cmd_s + TIME_EPS:
            return Command(now, 0.0, 0.0, State.ERROR, (f"loop: last command {age:.3f} s old",))
        return last
