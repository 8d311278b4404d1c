"""The robot description of a deployment: a strictly validated YAML file.

``load_robot(path)`` reads it with ``yaml.safe_load`` and builds :class:`RobotConfig` with
:func:`drlth.config.load_dataclass`: an unknown key, a wrong type, a bad range or an
unknown ROS message type is a :class:`~drlth.errors.ConfigError` naming the key.

Frames: ``base`` is the robot frame (x forward, y left, origin at the footprint's
centre, as in the simulator); ``odom`` is the odometry frame of goals and routes.
SI units and radians everywhere. ``configs/robot/scout.yaml`` and ``configs/robot/sim.yaml``
are examples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from drlth.config import load_dataclass, read_yaml
from drlth.errors import ConfigError

#: Message types each input or output topic may carry (ROS 2 names).
TOPIC_TYPES: dict[str, tuple[str, ...]] = {
    "camera": ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"),
    "fpv_mask": ("sensor_msgs/msg/Image",),
    "bev_map": ("sensor_msgs/msg/Image", "nav_msgs/msg/OccupancyGrid"),
    "scan": ("sensor_msgs/msg/LaserScan", "sensor_msgs/msg/PointCloud2"),
    "odom": ("nav_msgs/msg/Odometry",),
    "goal": ("geometry_msgs/msg/PoseStamped",),
    "route": ("nav_msgs/msg/Path",),
    "cmd_vel": ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped"),
    "status": ("std_msgs/msg/String",),
}


def _finite(where: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ConfigError(f"{where} must be finite, got {v}")


@dataclass(frozen=True)
class Extrinsic:
    """Pose of a sensor in the base frame [m, rad] (roll, pitch, yaw applied z-y-x)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _finite("extrinsic", self.x, self.y, self.z, self.roll, self.pitch, self.yaw)


@dataclass(frozen=True)
class Extrinsics:
    """Where the sensors sit. The LiDAR's pose turns its points into the base frame; the
    camera's is what a perception network needs (masks arrive already in the FPV view)."""

    camera: Extrinsic = field(default_factory=lambda: Extrinsic(x=1.1, z=1.2, pitch=0.1745))
    lidar: Extrinsic = field(default_factory=lambda: Extrinsic(z=0.8))


@dataclass(frozen=True)
class Limits:
    """Command bounds of the robot and of the policy."""

    v_max: float = 2.0
    """Largest forward speed [m/s] (the policy's action bound, paper)."""
    w_max: float = 1.0
    """Largest angular speed [rad/s] (paper)."""
    angular_scale: float = 1.0
    """Factor on every angular command (the paper halves w indoors: 0.5)."""

    def __post_init__(self) -> None:
        _finite("limits", self.v_max, self.w_max, self.angular_scale)
        if not (self.v_max > 0 and self.w_max > 0):
            raise ConfigError("limits.v_max and limits.w_max must be positive")
        if not 0.0 <= self.angular_scale <= 1.0:
            raise ConfigError(f"limits.angular_scale must be in [0, 1], got {self.angular_scale}")


@dataclass(frozen=True)
class Topic:
    """A ROS 2 topic: its name and message type."""

    name: str
    type: str


@dataclass(frozen=True)
class Topics:
    """Topic names and types (``type`` must be one of :data:`TOPIC_TYPES` for its key)."""

    camera: Topic = Topic("/camera/image_raw", "sensor_msgs/msg/Image")
    fpv_mask: Topic = Topic("/drlth/fpv_mask", "sensor_msgs/msg/Image")
    bev_map: Topic = Topic("/drlth/bev_map", "sensor_msgs/msg/Image")
    scan: Topic = Topic("/scan", "sensor_msgs/msg/LaserScan")
    odom: Topic = Topic("/odom", "nav_msgs/msg/Odometry")
    goal: Topic = Topic("/goal_pose", "geometry_msgs/msg/PoseStamped")
    route: Topic = Topic("/drlth/route", "nav_msgs/msg/Path")
    cmd_vel: Topic = Topic("/cmd_vel", "geometry_msgs/msg/TwistStamped")
    status: Topic = Topic("/drlth/status", "std_msgs/msg/String")

    def __post_init__(self) -> None:
        names = []
        for key, allowed in TOPIC_TYPES.items():
            t: Topic = getattr(self, key)
            if t.type not in allowed:
                raise ConfigError(
                    f"topics.{key}.type: unknown or unsupported message type {t.type!r}; "
                    f"choose one of {', '.join(allowed)}"
                )
            if not t.name.startswith("/") or " " in t.name:
                raise ConfigError(
                    f"topics.{key}.name must be an absolute topic name, got {t.name!r}"
                )
            names.append(t.name)
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigError(f"topics: the same name is used twice: {', '.join(dup)}")

    def items(self) -> list[tuple[str, Topic]]:
        """(key, topic) pairs in :data:`TOPIC_TYPES` order."""
        return [(k, getattr(self, k)) for k in TOPIC_TYPES]


@dataclass(frozen=True)
class Timeouts:
    """Largest age of each input and of the control loop before the watchdog stops [s]."""

    fpv_s: float = 0.3
    bev_s: float = 0.3
    scan_s: float = 0.3
    odom_s: float = 0.2
    loop_s: float = 0.25
    """Largest gap between two control ticks; a longer one is a stalled loop."""
    cmd_s: float = 0.5
    """A published command older than this is replaced by zero (twist_mux's 0.5 s)."""

    def __post_init__(self) -> None:
        for name in ("fpv_s", "bev_s", "scan_s", "odom_s", "loop_s", "cmd_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"timeouts.{name} must be a positive number, got {v}")


@dataclass(frozen=True)
class Zone:
    """One Collision Monitor polygon (Nav2 semantics), in the base frame.

    ``stop``: zero when >= ``min_points`` lie inside; ``slowdown``: the command times
    ``slowdown_ratio``; ``limit``: speeds clamped to ``linear_limit`` / ``angular_limit``;
    ``approach``: the footprint (``polygon`` empty) moved along the command for up to
    ``time_before_collision`` in steps of ``simulation_time_step``; a first contact at
    t scales the command by t / ``time_before_collision``.
    """

    name: str
    type: Literal["stop", "slowdown", "limit", "approach"]
    polygon: tuple[tuple[float, float], ...] = ()
    min_points: int = 4
    slowdown_ratio: float = 0.5
    linear_limit: float = 0.5
    angular_limit: float = 0.5
    time_before_collision: float = 2.0
    simulation_time_step: float = 0.1

    def __post_init__(self) -> None:
        where = f"safety.zones[{self.name}]"
        if self.type != "approach" and len(self.polygon) < 3:
            raise ConfigError(f"{where}.polygon needs at least 3 points")
        if self.polygon and len(self.polygon) < 3:
            raise ConfigError(f"{where}.polygon needs at least 3 points (or none: the footprint)")
        for p in self.polygon:
            _finite(f"{where}.polygon", *p)
        if self.min_points < 1:
            raise ConfigError(f"{where}.min_points must be >= 1")
        if not 0.0 <= self.slowdown_ratio <= 1.0:
            raise ConfigError(f"{where}.slowdown_ratio must be in [0, 1]")
        if not (self.linear_limit >= 0 and self.angular_limit >= 0):
            raise ConfigError(f"{where}: limits must be >= 0")
        if not (self.time_before_collision > 0 and 0 < self.simulation_time_step):
            raise ConfigError(
                f"{where}: time_before_collision and simulation_time_step must be > 0"
            )
        if self.simulation_time_step > self.time_before_collision:
            raise ConfigError(f"{where}.simulation_time_step must be <= time_before_collision")


@dataclass(frozen=True)
class SafetyConfig:
    """The safety layer between the policy and the wheels."""

    enabled: bool = True
    zones: tuple[Zone, ...] = ()
    source_timeout_s: float = 0.3
    """A point source older than this forces STOP (fail-closed)."""
    stop_hold_s: float = 0.5
    """After a stop, zeros are published for this long (bounded; no chatter)."""
    min_range_m: float = 0.05
    """LiDAR returns closer than this are dropped (the sensor's own body)."""
    min_height_m: float = 0.05
    """Point-cloud points lower than this above the ground (base frame z) are dropped: the
    ground itself (Nav2's ``min_height``). Planar scans have no height."""
    max_height_m: float = 2.0
    """Point-cloud points higher than this are dropped (overhangs the robot passes under)."""

    def __post_init__(self) -> None:
        if not self.min_height_m < self.max_height_m:
            raise ConfigError("safety.min_height_m must be below safety.max_height_m")
        names = [z.name for z in self.zones]
        if len(set(names)) != len(names):
            raise ConfigError(f"safety.zones: duplicate zone names {names}")
        if not (self.source_timeout_s > 0 and 0 <= self.stop_hold_s <= 10.0):
            raise ConfigError("safety.source_timeout_s must be > 0, stop_hold_s in [0, 10]")
        if not self.min_range_m >= 0:
            raise ConfigError("safety.min_range_m must be >= 0")


@dataclass(frozen=True)
class GoalConfig:
    """Route following: the subgoals a route is cut into and when they count as reached."""

    subgoal_spacing_m: float = 10.0
    subgoal_reach_m: float = 2.0
    goal_reach_m: float = 1.5
    subgoal_max_deviation_m: float | None = 0.5
    """Subgoals added in curves, as the simulator's scenarios add them
    (``ScenarioConfig.subgoal_max_deviation_m``); ``null``: every ``subgoal_spacing_m`` only."""

    def __post_init__(self) -> None:
        names = ["subgoal_spacing_m", "subgoal_reach_m", "goal_reach_m"]
        if self.subgoal_max_deviation_m is not None:
            names.append("subgoal_max_deviation_m")
        for name in names:
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not (math.isfinite(v) and v > 0)
            ):
                raise ConfigError(f"goal.{name} must be a positive number, got {v}")


@dataclass(frozen=True)
class PolicyConfig:
    """The exported policy and how it runs."""

    onnx: str | None = None
    """The ``.onnx`` file (``drlth export``); relative to the YAML file's folder."""
    period_s: float = 0.1
    """Policy period [s]: one frame enters the history per period (the training's 0.1 s)."""
    threads: int = 1
    """ONNX Runtime intra-op threads."""
    providers: tuple[Literal["tensorrt", "cuda", "cpu"], ...] = ("tensorrt", "cuda", "cpu")
    """Execution providers in order of preference; those not installed are skipped."""
    engine_cache: str | None = None
    """TensorRT engine cache folder (built on the first run, reused after)."""
    perception: Literal["masks", "learned"] = "masks"
    """``masks``: FPV and BEV masks arrive as inputs. ``learned``: the networks below make
    them (:mod:`drlth.deploy.perception`): camera images through ``erfnet``, LiDAR point
    clouds through ``bevnet``; a modality without a network still takes its mask."""
    erfnet: str | None = None
    """ERFNet ``.onnx`` (``drlth perception export``), relative to the YAML file's folder."""
    bevnet: str | None = None
    """BEV-network ``.onnx`` (``drlth perception export``), relative to the YAML's folder."""
    bevnet_lidar_height_m: float | None = None
    """Mounting height [m] of the LiDAR in the BEV network's training data, whose points are
    in that sensor's frame (``drlth data export``: the simulator's 1.1 m). The cloud goes to
    the base frame and then this far down, so a LiDAR mounted at another height shows the
    ground where the network learnt it. ``None``: this robot's own LiDAR height
    (``extrinsics.lidar.z``), i.e. the sensor frame's z unchanged."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period_s) and 0.01 <= self.period_s <= 1.0):
            raise ConfigError(f"policy.period_s must be in [0.01, 1] s, got {self.period_s}")
        if self.threads < 1:
            raise ConfigError("policy.threads must be >= 1")
        if not self.providers:
            raise ConfigError("policy.providers must name at least one provider")
        h = self.bevnet_lidar_height_m
        if h is not None and not (math.isfinite(h) and -5.0 <= h <= 5.0):
            raise ConfigError(f"policy.bevnet_lidar_height_m must be in [-5, 5] m, got {h}")
        nets = self.erfnet is not None or self.bevnet is not None
        if self.perception == "learned" and not nets:
            raise ConfigError("policy.perception: learned needs policy.erfnet or policy.bevnet")
        if self.perception == "masks" and nets:
            raise ConfigError(
                "policy.erfnet / policy.bevnet are set but policy.perception is 'masks': "
                "set perception: learned to use them"
            )


@dataclass(frozen=True)
class RobotConfig:
    """Everything the :class:`~drlth.deploy.navigator.Navigator` needs about a robot."""

    name: str = "robot"
    base_frame: str = "base_link"
    odom_frame: str = "odom"
    footprint: tuple[tuple[float, float], ...] = (
        (1.1, 0.75),
        (1.1, -0.75),
        (-1.1, -0.75),
        (-1.1, 0.75),
    )
    """Footprint polygon in the base frame [m] (the simulator's 2.2 m x 1.5 m box)."""
    limits: Limits = field(default_factory=Limits)
    extrinsics: Extrinsics = field(default_factory=Extrinsics)
    topics: Topics = field(default_factory=Topics)
    timeouts: Timeouts = field(default_factory=Timeouts)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    goal: GoalConfig = field(default_factory=GoalConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)

    def __post_init__(self) -> None:
        pc = self.policy
        if (
            pc.perception == "learned"
            and pc.bevnet
            and not self.topics.scan.type.endswith("PointCloud2")
        ):
            raise ConfigError(
                "policy.bevnet needs the LiDAR as a point cloud: set topics.scan.type to "
                f"sensor_msgs/msg/PointCloud2 (got {self.topics.scan.type})"
            )
        if (
            pc.perception == "learned"
            and pc.erfnet
            and self.topics.camera.type.endswith("CompressedImage")
        ):
            raise ConfigError("policy.erfnet takes raw images: topics.camera.type Image")
        if len(self.footprint) < 3:
            raise ConfigError("footprint needs at least 3 points")
        for p in self.footprint:
            _finite("footprint", *p)


def input_keys(robot: RobotConfig) -> tuple[str, ...]:
    """The :class:`Topics` keys the Navigator of ``robot`` needs (``route`` aside): the
    camera instead of the FPV mask with ERFNet, no BEV map with the BEV network (the LiDAR
    cloud on ``scan`` makes it), the LiDAR when the safety layer or the BEV network is on."""
    pc = robot.policy
    learned = pc.perception == "learned"
    keys = ["camera" if learned and pc.erfnet else "fpv_mask"]
    if not (learned and pc.bevnet):
        keys.append("bev_map")
    if robot.safety.enabled or (learned and pc.bevnet):
        keys.append("scan")
    return (*keys, "odom", "goal")


def load_robot(path: str | Path) -> RobotConfig:
    """The robot YAML at ``path``, strictly validated; the ``.onnx`` paths of ``policy``
    (``onnx``, ``erfnet``, ``bevnet``) are made absolute.

    :raises ConfigError: naming the bad key (unknown key, type, range, message type).
    """
    path = Path(path)
    cfg = load_dataclass(RobotConfig, read_yaml(path))
    from dataclasses import replace

    paths = {}
    for key in ("onnx", "erfnet", "bevnet"):
        value = getattr(cfg.policy, key)
        if value is not None and not Path(value).is_absolute():
            paths[key] = str((path.parent / value).resolve())
    return replace(cfg, policy=replace(cfg.policy, **paths)) if paths else cfg
