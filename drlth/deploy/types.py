"""Typed, timestamped inputs and outputs of the :class:`~drlth.deploy.navigator.Navigator`.

Times are seconds on the robot's clock (ROS time in the adapter, simulation time in the
simulator, an injected clock in the tests). Poses of ``Odometry``, ``Goal`` and ``Route``
are in the odometry frame; ``Scan`` and ``PointCloud`` in their sensor's frame (the robot
YAML's LiDAR extrinsic takes them to the base frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np


@dataclass(frozen=True)
class FpvMask:
    """FPV traversability mask, 84 x 84 uint8 {0, 1} (1 = visible free drivable ground)."""

    stamp: float
    mask: np.ndarray


@dataclass(frozen=True)
class CameraImage:
    """A raw RGB camera image [H, W, 3] uint8; needs learned perception (``policy.erfnet``)."""

    stamp: float
    image: np.ndarray


@dataclass(frozen=True)
class BevMap:
    """BEV traversability map, 64 x 64 uint8 {0, 1}, heading-up (row 0 farthest ahead)."""

    stamp: float
    grid: np.ndarray


@dataclass(frozen=True)
class Scan:
    """A planar LiDAR scan (``sensor_msgs/LaserScan``): beam k at angle_min + k * increment."""

    stamp: float
    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float


@dataclass(frozen=True)
class PointCloud:
    """LiDAR points [N, 3] (x, y, z) in the LiDAR frame [m], with the intensity [N] when the
    driver gives it (the BEV network's fourth feature; zeros when absent)."""

    stamp: float
    points: np.ndarray
    intensity: np.ndarray | None = None


@dataclass(frozen=True)
class Odometry:
    """Pose (x, y, yaw) in the odometry frame and body velocities (v, w)."""

    stamp: float
    x: float
    y: float
    yaw: float
    v: float
    w: float


@dataclass(frozen=True)
class Goal:
    """A goal point in the odometry frame [m]."""

    stamp: float
    x: float
    y: float


@dataclass(frozen=True)
class Route:
    """A route in the odometry frame: polyline [P, 2] from start to goal [m]."""

    stamp: float
    points: np.ndarray


class State(str, Enum):
    """What the Navigator's command is."""

    OK = "ok"  #: the policy's command, untouched
    LIMITED = "limited"  #: reduced by a slowdown, limit or approach zone
    STOPPED = "stopped"  #: zero by a stop zone (or its hold)
    ARRIVED = "arrived"  #: zero: the final goal is reached
    ERROR = "error"  #: zero: a watchdog fault (stale / missing / invalid input, exception)


@dataclass(frozen=True)
class Command:
    """A velocity command (v [m/s], w [rad/s]) with its status."""

    stamp: float
    v: float
    w: float
    state: State
    reasons: tuple[str, ...] = ()
    policy: tuple[float, float] | None = field(default=None)
    """The policy's own command before the safety layer (None when it did not run)."""

    @property
    def is_zero(self) -> bool:
        return self.v == 0.0 and self.w == 0.0
