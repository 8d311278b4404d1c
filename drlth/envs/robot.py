"""The robot the environments simulate, for the code above them: action bounds and footprint.

Everything here derives from :class:`~drlth.sim.world.WorldConfig` (the robot's box and
velocity bounds) and :class:`~drlth.sim.sensors.SensorConfig` (the LiDAR range), so the env's
``action_space``, the classical planners, the trainers' clipping and the toy scene agree with
the simulator by construction. An env instance's own bounds are its
``single_action_space`` (:func:`action_limits` of its ``WorldConfig``); the module constants
are those of the default ``WorldConfig`` (the paper's robot: v in [0, 2] m/s, w in [-1, 1]
rad/s, a 2.2 m x 1.5 m box).
"""

from __future__ import annotations

import numpy as np

from drlth.sim.sensors import SensorConfig
from drlth.sim.world import WorldConfig

__all__ = [
    "HALF_LENGTH",
    "HALF_WIDTH",
    "LIDAR_RANGE_M",
    "V_MAX",
    "V_MIN",
    "W_MAX",
    "W_MIN",
    "action_limits",
    "footprint_distance",
]


def action_limits(world: WorldConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(low [2], high [2]) float32 of the action (v [m/s], w [rad/s]) of a world: the env's
    ``Box`` bounds (``world`` None: the default ``WorldConfig``)."""
    w = world or WorldConfig()
    return (
        np.array([0.0, -w.w_max], np.float32),
        np.array([w.v_max, w.w_max], np.float32),
    )


_WORLD = WorldConfig()
#: Action bounds of the default robot: v in [V_MIN, V_MAX] m/s, w in [W_MIN, W_MAX] rad/s.
V_MIN, V_MAX = 0.0, _WORLD.v_max
W_MIN, W_MAX = -_WORLD.w_max, _WORLD.w_max
#: Footprint half-extents [m] of the default robot (its box is centred on the pose).
HALF_LENGTH, HALF_WIDTH = 0.5 * _WORLD.robot_length, 0.5 * _WORLD.robot_width
#: LiDAR maximum range [m] (returns at or beyond it are "no hit").
LIDAR_RANGE_M = SensorConfig().lidar_range


def footprint_distance(
    px,
    py,
    pose_x,
    pose_y,
    pose_yaw,
    half_length: float = HALF_LENGTH,
    half_width: float = HALF_WIDTH,
) -> np.ndarray:
    """Distance [m] from points to the robot footprint at poses (0 inside); broadcasts.

    :param px, py: point coordinates [...].
    :param pose_x, pose_y, pose_yaw: poses of the box centre [...].
    """
    dx = px - pose_x
    dy = py - pose_y
    c, s = np.cos(pose_yaw), np.sin(pose_yaw)
    lx = np.abs(c * dx + s * dy) - half_length
    ly = np.abs(-s * dx + c * dy) - half_width
    return np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
