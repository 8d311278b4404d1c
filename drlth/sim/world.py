"""The world: E environments of one scenario, stepped together.

State is struct-of-arrays (docs/ARCHITECTURE.md); each control step runs the
crowd model once (ORCA or social force, at the control period), then the
physics sub-steps (<= 0.05 s): robot unicycle, pedestrian integration against
static geometry, vehicles and cyclists (IDM + kinematic bicycle), and the
robot's collision check at every sub-step. Sensors render on request, or at
the end of the step (``step(..., sense_into=...)``). All of a step's per-env work
runs in one kernel call per chunk of consecutive environments, the chunks side by
side on threads (:func:`drlth.sim.physics.run_chunks`); what stays in Python is the
bookkeeping on [E] arrays and the episode resets (the layout of a new episode:
:class:`~drlth.sim.layout.EpisodeLayout`, a base of :class:`World`).

Every environment owns its ``numpy.random.Generator`` (episode layout) and a
64-bit seed per episode for the counter-based draws inside kernels, so an
environment's trajectory does not depend on the batch it is stepped in.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field

import numba
import numpy as np

from drlth.errors import ConfigError
from drlth.maps import load_town
from drlth.maps.town import Surface
from drlth.sim import kernel_cache
from drlth.sim.crowd import build_obstacles, get_crowd_model
from drlth.sim.crowd.orca import CrowdInputs, OrcaStep, orca_velocities
from drlth.sim.geometry import COLLISION_CLASSES
from drlth.sim.kernels import (
    HeadingGrid,
    RouteOutcome,
    Subgoals,
    goals_env,
    pack_primitives,
    preferred_velocities,
    route_progress,
)
from drlth.sim.layout import WEATHERS, EpisodeLayout
from drlth.sim.physics import run_chunks
from drlth.sim.scenario import Route, ScenarioConfig
from drlth.sim.sensors import SensorConfig, SensorRig
from drlth.sim.state import Pedestrians, PhysicsArgs, Robot, Scene, StepBuffers, StepParams
from drlth.sim.traffic.lanes import LaneGraph
from drlth.sim.traffic.params import CyclistParams, VehicleParams
from drlth.sim.traffic.state import CYCLIST_HEIGHT, VEHICLE_HEIGHT, TrafficState
from drlth.sim.walkers import CROWD_MODES, PERM_ROAD, walk_levels

_WALK_LEVELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def walk_levels_cached(town, crosswalk_m: float) -> np.ndarray:
    """:func:`~drlth.sim.walkers.walk_levels` of a town, computed once per town object
    and crosswalk depth (held while the town is)."""
    per_town = _WALK_LEVELS.setdefault(town, {})
    key = float(crosswalk_m)
    if key not in per_town:
        per_town[key] = walk_levels(town.surface, town.resolution, key)
    return per_town[key]


@dataclass(frozen=True)
class WorldConfig:
    """Physics, robot and crowd parameters of the world (SI units)."""

    control_dt: float = 0.1
    """Decision period [s] (DESIGN.md decision)."""
    physics_dt: float = 0.05
    """Largest physics sub-step [s]; collisions are checked at every sub-step."""
    robot_length: float = 2.2
    """Robot box length [m] (paper)."""
    robot_width: float = 1.5
    """Robot box width [m] (paper)."""
    robot_height: float = 1.0
    """Robot height [m], as other agents' sensors would see it."""
    v_max: float = 2.0
    """Linear velocity bound [m/s] (paper)."""
    w_max: float = 1.0
    """Angular velocity bound [rad/s] (paper)."""
    ped_radius: tuple[float, float] = (0.25, 0.35)
    """Uniform range of pedestrian radii [m]."""
    ped_speed: tuple[float, float] = (0.8, 1.5)
    """Uniform range of preferred walking speeds [m/s]."""
    ped_height: float = 1.75
    """Pedestrian height seen by the camera [m]."""
    spawn_clearance_m: float = 6.0
    """No agent spawns closer than this to the robot's start [m]."""
    subgoal_reach_m: float = 2.0
    """A subgoal counts as reached within this distance of the robot centre [m]."""
    subgoal_pass_m: float = 4.0
    """A subgoal also counts as reached once the robot has passed it within this distance
    (beyond the line through it across the route's next leg) [m]; ``subgoal_reach_m`` or
    less turns this off (the first build's rule). *Decision* (DECISIONS.md, "Subgoals"):
    without it a subgoal missed by 2.1 m stays the target behind the robot, and the policy
    must turn back to a point of the route it has already driven past."""
    goal_reach_m: float = 1.5
    """The final goal counts as reached within this distance [m]."""
    time_limit_speed: float = 1.0
    """Episode time limit = route length / this speed + slack [m/s]."""
    time_limit_slack_s: float = 30.0
    """Slack added to the time limit [s]."""
    weather: str = "sunny"
    """Weather of every episode, or ``random`` to draw one per episode."""
    max_spawn_attempts: int = 200
    """Bounded attempts per agent when placing a scenario."""
    crowd_params: dict = field(default_factory=dict)
    """Overrides of the crowd model's parameters (keys of its params dataclass)."""
    actuator: str = "lag"
    """Robot actuator model: ``lag`` (first-order lag, then acceleration limits; the
    default, DESIGN.md section 8) or ``ideal`` (the command is the velocity at once, as
    in the first build)."""
    actuator_tau_s: float = 0.1
    """Time constant of the first-order lag from command to velocity [s]."""
    accel_v: float = 1.5
    """Largest linear acceleration [m/s^2] (a UGV of the AgileX Scout's class)."""
    decel_v: float = 3.0
    """Largest linear deceleration (braking) [m/s^2]."""
    accel_w: float = 3.0
    """Largest angular acceleration [rad/s^2]."""

    def __post_init__(self) -> None:
        if not (0 < self.physics_dt <= 0.05 + 1e-12):
            raise ConfigError("world.physics_dt must be in (0, 0.05] s")
        if not self.control_dt >= self.physics_dt:
            raise ConfigError("world.control_dt must be >= world.physics_dt")
        if self.weather not in WEATHERS + ("random",):
            raise ConfigError(
                f"unknown weather {self.weather!r}; choose one of {', '.join(WEATHERS)} or random"
            )
        for name in ("ped_radius", "ped_speed"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise ConfigError(f"world.{name} must be a range 0 <= low <= high")
        if self.max_spawn_attempts < 1:
            raise ConfigError("world.max_spawn_attempts must be >= 1")
        for name in ("subgoal_reach_m", "subgoal_pass_m", "goal_reach_m"):
            if not (getattr(self, name) >= 0 and math.isfinite(getattr(self, name))):
                raise ConfigError(f"world.{name} must be a finite number >= 0")
        if self.actuator not in ("lag", "ideal"):
            raise ConfigError(f"unknown world.actuator {self.actuator!r}; choose lag or ideal")
        if not (self.actuator_tau_s >= 0 and math.isfinite(self.actuator_tau_s)):
            raise ConfigError("world.actuator_tau_s must be a finite number >= 0")
        for name in ("accel_v", "decel_v", "accel_w"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"world.{name} must be positive")

    def actuate(
        self, v: np.ndarray, w: np.ndarray, v_cmd: np.ndarray, w_cmd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The robot's velocities after one control period under commands (v_cmd, w_cmd)
        from velocities (v, w): a first-order lag of time constant ``actuator_tau_s``,
        then the acceleration limits. ``ideal`` returns the commands. The result is
        held for the control period (the physics sub-steps integrate it exactly)."""
        if self.actuator == "ideal":
            return v_cmd, w_cmd
        dt = self.control_dt
        gain = 1.0 - math.exp(-dt / self.actuator_tau_s) if self.actuator_tau_s > 0 else 1.0
        dv = np.clip(gain * (v_cmd - v), -self.decel_v * dt, self.accel_v * dt)
        dw = np.clip(gain * (w_cmd - w), -self.accel_w * dt, self.accel_w * dt)
        return v + dv, w + dw


@dataclass
class StepOutcome:
    """What one control step produced, per environment [E]."""

    collision: np.ndarray  # int8 class code (see geometry.COLLISION_CLASSES)
    min_ped_dist: np.ndarray  # [m] smallest surface distance to a pedestrian during the step
    d_target: np.ndarray  # [m] distance to the step's target after moving
    switched: np.ndarray  # bool: the subgoal was reached and the next became current
    d_target_new: np.ndarray  # [m] distance to the new target
    success: np.ndarray  # bool: the final goal was reached
    wrong_way: np.ndarray  # bool: heading against the lane direction
    u: np.ndarray  # [m/s^2] linear acceleration


class World(EpisodeLayout):
    """E environments of one scenario on one town: their state, the step and the queries;
    episode resets (:meth:`~drlth.sim.layout.EpisodeLayout.reset_env`) are inherited from
    :class:`~drlth.sim.layout.EpisodeLayout`.

    :param scenario: what each episode holds.
    :param num_envs: E.
    :param config: physics and robot parameters.
    :param sensor_config: sensor parameters (``None``: defaults).
    """

    def __init__(
        self,
        scenario: ScenarioConfig,
        num_envs: int,
        config: WorldConfig | None = None,
        sensor_config: SensorConfig | None = None,
    ) -> None:
        if num_envs < 1:
            raise ConfigError(f"num_envs must be >= 1, got {num_envs}")
        kernel_cache.announce_compile()  # a cold cache compiles for a while: say so
        self.scenario = scenario
        self.config = cfg = config or WorldConfig()
        self.num_envs = E = int(num_envs)
        self.town = town = load_town(scenario.town)
        self.drivable = np.ascontiguousarray(town.drivable, np.uint8)
        # walk levels (drlth.sim.walkers): 0 none, 1 sidewalk, 2 shoulder, 3 crosswalk, 4 road
        self.walkable = walk_levels_cached(town, scenario.crosswalk_m)
        self.walk_mode = CROWD_MODES[scenario.crowd]
        self.occluder = np.ascontiguousarray(town.surface == Surface.VOID, np.uint8)
        self.lane_heading = np.asarray(town.lane_heading, np.float32)
        self.ox, self.oy = float(town.origin[0]), float(town.origin[1])
        self.res = float(town.resolution)
        self.graph = LaneGraph.from_town(town)
        self.sensor_config = sensor_config or SensorConfig()
        self.sensors = SensorRig(
            self.sensor_config, self.drivable, self.occluder, town.origin, town.resolution
        )
        model = get_crowd_model(scenario.crowd_model)
        from drlth.config import load_dataclass

        params = dict(cfg.crowd_params)
        if "dt" in {f for f in model.params_cls.__dataclass_fields__}:
            params.setdefault("dt", cfg.control_dt)
        self.crowd_params = load_dataclass(model.params_cls, params, "world.crowd_params")
        self.crowd_velocities = model.velocities
        self.n_sub = max(1, int(math.ceil(cfg.control_dt / cfg.physics_dt - 1e-9)))
        self.sub_dt = cfg.control_dt / self.n_sub

        Mp, Mc, Mv = scenario.pedestrians, scenario.cyclists, scenario.vehicles
        Ms = scenario.parked_cars + scenario.barriers
        f32 = np.float32
        # robot [E]
        self.robot_pose = np.zeros((E, 3), np.float64)
        self.robot_v = np.zeros(E, np.float64)
        self.robot_w = np.zeros(E, np.float64)
        # pedestrians [E, Mp]
        self.ped_pos = np.zeros((E, Mp, 2), f32)
        self.ped_vel = np.zeros((E, Mp, 2), f32)
        self.ped_pref = np.zeros((E, Mp, 2), f32)
        self._orca_out = np.zeros((E, Mp, 2), f32)  # ORCA's new velocities, then copied
        self.ped_radius = np.zeros((E, Mp), f32)
        self.ped_vpref = np.zeros((E, Mp), f32)
        self.ped_goal = np.zeros((E, Mp, 2), f32)
        self.ped_home = np.zeros((E, Mp, 2), f32)
        self.ped_wander = np.zeros((E, Mp), f32)
        self.ped_active = np.zeros((E, Mp), bool)
        self.ped_standing = np.zeros((E, Mp), bool)
        self.ped_ignore_robot = np.zeros((E, Mp), bool)
        self.ped_goal_count = np.zeros((E, Mp), np.int64)
        self.ped_blocked = np.zeros((E, Mp), bool)
        self.ped_level = np.full((E, Mp), PERM_ROAD, np.uint8)  # walk permission per leg
        # vehicles and cyclists
        self.traffic = TrafficState.empty(E, Mv, Mc)
        # static obstacles [E, Ms]
        self.static_box = np.zeros((E, Ms, 5), f32)
        self.static_height = np.zeros((E, Ms), f32)
        self.static_active = np.zeros((E, Ms), bool)
        self.obstacles = build_obstacles(self.static_box, num_envs=E)
        # episode bookkeeping
        self.seed = np.zeros(E, np.uint64)
        self.steps = np.zeros(E, np.int64)
        self.time = np.zeros(E, np.float64)
        self.time_limit = np.zeros(E, np.float64)
        self.weather = np.zeros(E, np.int64)
        self.routes: list[Route | None] = [None] * E
        self.subgoal_index = np.zeros(E, np.int64)
        self.subgoals = np.zeros((E, 0, 2), np.float64)
        self.n_subgoals = np.zeros(E, np.int64)
        # sensor primitives (robot excluded)
        self.discs = np.zeros((E, Mp + Mc, 4), f32)
        self.boxes = np.zeros((E, Mv + Ms, 6), f32)
        self._ext_pos = np.zeros((E, 1 + Mv + Mc, 2), f32)
        self._ext_vel = np.zeros((E, 1 + Mv + Mc, 2), f32)
        self._ext_radius = np.zeros((E, 1 + Mv + Mc), f32)
        self._ext_active = np.zeros((E, 1 + Mv + Mc), bool)
        # what the traffic sees besides itself: the robot box, then the static boxes
        self._traffic_boxes = np.zeros((E, 1 + Ms, 6), f32)
        self._traffic_box_vel = np.zeros((E, 1 + Ms, 2), f32)
        self._vehicle_params = VehicleParams().as_array()
        self._cyclist_params = CyclistParams().as_array()

    # ------------------------------------------------------------------ step

    def _update_goals(self, envs: np.ndarray) -> None:
        """New goals for the pedestrians of ``envs`` that reached theirs or were blocked
        (the other environments are left alone)."""
        peds, scene, params = self._ped_arrays(), self._scene(), self._step_params()
        for e in envs:
            goals_env(int(e), peds, scene, params)

    def _crowd(self) -> OrcaStep | None:
        """This step's crowd velocities: set here by the crowd model (returns ``None``) or,
        for ORCA, the arguments (an :class:`~drlth.sim.crowd.orca.OrcaStep`) with which
        :func:`~drlth.sim.physics.physics_step` computes them per env, inside the step (the
        same velocities as ``orca_velocities``)."""
        tr = self.traffic
        Mv = tr.veh_pos.shape[1]
        preferred_velocities(
            self.ped_pos,
            self.ped_goal,
            self.ped_vpref,
            self.ped_active,
            self.ped_standing,
            self.ped_pref,
            1.0,
        )
        ep, ev, er, ea = self._ext_pos, self._ext_vel, self._ext_radius, self._ext_active
        ep[:, 0] = self.robot_pose[:, :2]
        yaw = self.robot_pose[:, 2]
        ev[:, 0, 0] = self.robot_v * np.cos(yaw)
        ev[:, 0, 1] = self.robot_v * np.sin(yaw)
        er[:, 0] = 0.5 * math.hypot(self.config.robot_length, self.config.robot_width)
        ea[:, 0] = True
        ep[:, 1 : 1 + Mv] = tr.veh_pos
        ev[:, 1 : 1 + Mv] = tr.vehicle_velocity()
        er[:, 1 : 1 + Mv] = 0.5 * tr.veh_length
        ea[:, 1 : 1 + Mv] = tr.veh_active
        ep[:, 1 + Mv :] = tr.cyc_pos
        ev[:, 1 + Mv :] = tr.cyclist_velocity()
        er[:, 1 + Mv :] = tr.cyc_radius
        ea[:, 1 + Mv :] = tr.cyc_active
        max_speed = np.maximum(self.ped_vpref, 0.3).astype(np.float32)
        if self.crowd_velocities is orca_velocities:
            inputs = CrowdInputs(
                self.ped_pos, self.ped_vel, self.ped_pref, self.ped_radius, max_speed,
                self.ped_active, self.obstacles, ep, ev, er, ea, self.ped_ignore_robot,
            )  # fmt: skip
            return OrcaStep.build(inputs, self.crowd_params, self._orca_out)
        self.crowd_velocities(
            self.ped_pos,
            self.ped_vel,
            self.ped_pref,
            self.ped_radius,
            max_speed,
            self.ped_active,
            self.crowd_params,
            obstacles=self.obstacles,
            ext_pos=ep,
            ext_vel=ev,
            ext_radius=er,
            ext_active=ea,
            ped_ignore_robot=self.ped_ignore_robot,
            out=self.ped_vel,
        )
        return None

    def _pack_primitives(self) -> None:
        """Fill the sensor discs and boxes (robot excluded) from the state."""
        tr = self.traffic
        pack_primitives(
            self._ped_arrays(), tr.vehicle_arrays(), tr.cyclist_arrays(), self._scene(),
            self._step_params(), self.discs, self.boxes, 0, self.num_envs,
        )  # fmt: skip

    def _ped_arrays(self) -> Pedestrians:
        return Pedestrians(
            self.ped_pos, self.ped_vel, self.ped_radius, self.ped_active, self.ped_blocked,
            self.ped_goal, self.ped_home, self.ped_wander, self.ped_standing,
            self.ped_goal_count, self.ped_level,
        )  # fmt: skip

    def _scene(self) -> Scene:
        return Scene(
            self.static_box, self.static_height, self.static_active,
            self.walkable, self.drivable, self.ox, self.oy, self.res,
        )  # fmt: skip

    def _step_params(self) -> StepParams:
        """The step's parameters (every kernel that takes a ``StepParams`` gets one built
        here: the same field types, so one compile of each)."""
        return StepParams(
            self.n_sub, self.sub_dt, self.config.ped_height, self.seed, 0.5, self.walk_mode,
            self.scenario.cross_factor, self.traffic.env_seed, VEHICLE_HEIGHT, CYCLIST_HEIGHT,
            self._vehicle_params, self._cyclist_params,
        )  # fmt: skip

    def _physics_groups(
        self, v_cmd: np.ndarray, w_cmd: np.ndarray, collision: np.ndarray, min_ped: np.ndarray
    ) -> PhysicsArgs:
        """The named groups :func:`~drlth.sim.physics.physics_step` takes as its first
        argument, a :class:`~drlth.sim.state.PhysicsArgs`: robot (with the commands
        ``v_cmd``, ``w_cmd`` [E]), pedestrians, vehicles, cyclists, lanes, scene,
        parameters and buffers (``collision`` int8 [E] and ``min_ped`` float64 [E] written
        in place)."""
        cfg = self.config
        tr = self.traffic
        robot = Robot(
            self.robot_pose, v_cmd, w_cmd,
            0.5 * cfg.robot_length, 0.5 * cfg.robot_width, cfg.robot_height,
        )  # fmt: skip
        buf = StepBuffers(
            self.discs, self.boxes, self._traffic_boxes, self._traffic_box_vel, collision, min_ped
        )
        return PhysicsArgs(
            robot, self._ped_arrays(), tr.vehicle_arrays(), tr.cyclist_arrays(),
            self.graph.arrays(), self._scene(), self._step_params(), buf,
        )  # fmt: skip

    def step(self, action: np.ndarray, sense_into: tuple | None = None) -> StepOutcome:
        """Advance every environment by one control period with commands ``action`` [E, 2].

        ``action`` must already be inside the bounds (the env clips and reports).
        ``sense_into``: optional (fpv, bev, ranges) buffers as for :meth:`sense`, filled
        with the sensors at the end of the step in the same kernel calls (the same
        output as calling :meth:`sense` after the step).
        """
        cfg = self.config
        E = self.num_envs
        v_cmd, w_cmd = cfg.actuate(
            self.robot_v,
            self.robot_w,
            action[:, 0].astype(np.float64),
            action[:, 1].astype(np.float64),
        )
        # Eq. 10's u: the robot's own linear acceleration over the control period
        u = (v_cmd - self.robot_v) / cfg.control_dt
        self.robot_v[:] = v_cmd
        self.robot_w[:] = w_cmd
        crowd = self._crowd()
        collision = np.zeros(E, np.int8)
        min_ped = np.full(E, np.inf)
        # the step counter first: the sensors' draws of this step use the new count
        self.steps += 1
        self.time += cfg.control_dt
        sensor = None
        if sense_into is not None:
            sensor = self.sensors.kernel_args(self.weather, self.seed, self.steps, sense_into)
        run_chunks(
            (self._physics_groups(v_cmd, w_cmd, collision, min_ped), crowd, sensor),
            E,
            numba.get_num_threads(),
        )
        progress = RouteOutcome(
            np.empty(E), np.empty(E, bool), np.empty(E), np.empty(E, bool), np.empty(E, bool)
        )
        route_progress(
            self.robot_pose, Subgoals(self.subgoals, self.subgoal_index, self.n_subgoals),
            collision, cfg.goal_reach_m, cfg.subgoal_reach_m, cfg.subgoal_pass_m,
            HeadingGrid(self.lane_heading, self.ox, self.oy, self.res), progress,
        )  # fmt: skip
        # RouteOutcome's fields are StepOutcome's d_target .. wrong_way, in its order
        return StepOutcome(collision, min_ped, *progress, u=u)

    # ------------------------------------------------------------------ queries

    def wrong_way(self) -> np.ndarray:
        """[E] bool: the robot heads more than 90 deg away from the lane direction under it."""
        col = np.floor((self.robot_pose[:, 0] - self.ox) / self.res).astype(np.int64)
        row = np.floor((self.robot_pose[:, 1] - self.oy) / self.res).astype(np.int64)
        ny, nx = self.lane_heading.shape
        inside = (row >= 0) & (row < ny) & (col >= 0) & (col < nx)
        h = np.full(self.num_envs, np.nan, np.float32)
        h[inside] = self.lane_heading[row[inside], col[inside]]
        diff = np.cos(self.robot_pose[:, 2] - h.astype(np.float64))
        return np.nan_to_num(diff, nan=1.0) < 0.0

    def goal_robot_frame(self) -> np.ndarray:
        """[E, 3] current subgoal as (distance, cos bearing, sin bearing) in the robot frame."""
        E = self.num_envs
        target = self.subgoals[np.arange(E), self.subgoal_index]
        dx = target[:, 0] - self.robot_pose[:, 0]
        dy = target[:, 1] - self.robot_pose[:, 1]
        d = np.hypot(dx, dy)
        bearing = np.arctan2(dy, dx) - self.robot_pose[:, 2]
        return np.stack([d, np.cos(bearing), np.sin(bearing)], axis=1).astype(np.float32)

    def goal_world(self) -> np.ndarray:
        """[E, 2] current subgoal in the world frame."""
        return self.subgoals[np.arange(self.num_envs), self.subgoal_index].copy()

    def sense(self, fpv: np.ndarray, bev: np.ndarray, ranges: np.ndarray) -> None:
        """Render every env's sensors into the given buffers [E, 84, 84], [E, 64, 64], [E, R]."""
        self.sensors.observe(
            self.robot_pose,
            self.discs,
            self.boxes,
            self.weather,
            self.seed,
            self.steps,
            out=(fpv, bev, ranges),
        )

    def sense_subset(
        self, envs: np.ndarray, fpv: np.ndarray, bev: np.ndarray, ranges: np.ndarray
    ) -> None:
        """Like :meth:`sense` for the environments ``envs`` only (rows of the full buffers).

        An environment's sensor output depends only on its own state, so this
        writes exactly what :meth:`sense` would write into those rows.
        """
        envs = np.asarray(envs, np.int64)
        out = self.sensors.observe(
            self.robot_pose[envs],
            self.discs[envs],
            self.boxes[envs],
            self.weather[envs],
            self.seed[envs],
            self.steps[envs],
        )
        fpv[envs], bev[envs], ranges[envs] = out

    def agents_robot_frame(self, k: int = 32, radius: float = 15.0) -> np.ndarray:
        """[E, k, 7] nearest agents within ``radius`` in the robot frame.

        Columns: px, py, vx, vy, radius, class (1 ped, 2 cyclist, 3 vehicle, 4 static), valid.
        """
        E = self.num_envs
        tr = self.traffic
        out = np.zeros((E, k, 7), np.float32)
        pos = np.concatenate(
            [self.ped_pos, tr.cyc_pos, tr.veh_pos, self.static_box[:, :, :2]], axis=1
        ).astype(np.float64)
        vel = np.concatenate(
            [
                self.ped_vel,
                tr.cyclist_velocity(),
                tr.vehicle_velocity(),
                np.zeros(self.static_box.shape[:2] + (2,), np.float32),
            ],
            axis=1,
        ).astype(np.float64)
        rad = np.concatenate(
            [
                self.ped_radius,
                tr.cyc_radius,
                0.5 * np.hypot(tr.veh_length, tr.veh_width),
                np.hypot(self.static_box[:, :, 3], self.static_box[:, :, 4]),
            ],
            axis=1,
        )
        cls = np.concatenate(
            [
                np.full(self.ped_radius.shape, 1.0),
                np.full(tr.cyc_radius.shape, 2.0),
                np.full(tr.veh_length.shape, 3.0),
                np.full(self.static_height.shape, 4.0),
            ],
            axis=1,
        )
        act = np.concatenate([self.ped_active, tr.cyc_active, tr.veh_active, self.static_active], 1)
        c = np.cos(self.robot_pose[:, 2])[:, None]
        s = np.sin(self.robot_pose[:, 2])[:, None]
        dx = pos[:, :, 0] - self.robot_pose[:, None, 0]
        dy = pos[:, :, 1] - self.robot_pose[:, None, 1]
        px, py = c * dx + s * dy, -s * dx + c * dy
        vx, vy = c * vel[:, :, 0] + s * vel[:, :, 1], -s * vel[:, :, 0] + c * vel[:, :, 1]
        dist = np.where(act, np.hypot(dx, dy), np.inf)
        dist = np.where(dist <= radius, dist, np.inf)
        order = np.argsort(dist, axis=1, kind="stable")[:, :k]
        rows = np.arange(E)[:, None]
        n = min(k, order.shape[1])
        sel = order[:, :n]
        valid = np.isfinite(dist[rows, sel])
        for j, arr in enumerate((px, py, vx, vy, rad, cls)):
            out[:, :n, j] = np.where(valid, arr[rows, sel], 0.0)
        out[:, :n, 6] = valid
        return out

    def collision_name(self, code: int) -> str:
        """Name of a collision class code."""
        return COLLISION_CLASSES[int(code)]
