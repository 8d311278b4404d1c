"""The ROS 2 node: a thin adapter around the :class:`~drlth.deploy.navigator.Navigator`.

``rclpy`` comes with a ROS 2 install (Humble or Jazzy), not from PyPI, so it is imported
only when the node starts; everything else here and the message conversion
(:mod:`drlth.deploy.convert`) is pure Python and tested with ``rosbags``' message types.
The node itself cannot run in CI (no ROS there): docs/DEPLOYMENT.md.

Run: ``python3 -m drlth.deploy.ros2 --robot /path/robot.yaml [--onnx FILE] --ros-args
-p publish_rate_hz:=20.0`` (or the launch file ``launch/drlth_navigator.launch.py``).
``--robot`` and ``--onnx`` are plain arguments, checked before ROS starts; the ROS
parameter ``publish_rate_hz`` (double, 20) sets the ``cmd_vel`` timer, which sends the
last command, or zero once that is older than ``timeouts.cmd_s`` (a stalled loop).

The control timer runs at ``policy.period_s``. Topics and types come from the YAML
(``cmd_vel`` as ``Twist`` or ``TwistStamped``). QoS: the sensor streams (masks, scan)
best effort, depth 5 (ROS's sensor-data profile); odometry reliable, depth 10; goal and
route reliable + transient local, depth 1 (a late-joining node still gets the goal);
``cmd_vel`` and status reliable, depth 10. Time is the node clock (``use_sim_time``
works); sensor stamps must be on the same clock.
"""

from __future__ import annotations

import array
import importlib
import sys
from dataclasses import replace

import numpy as np

from drlth.deploy import convert
from drlth.errors import DrlthError

#: The Navigator's source of each input topic (Topics key -> watchdog source).
SOURCE = {"camera": "fpv", "fpv_mask": "fpv", "bev_map": "bev", "scan": "scan",
          "odom": "odom", "goal": "goal", "route": "goal"}  # fmt: skip

#: QoS kind of each input topic (see the module docstring).
QOS_KIND = {
    "camera": "sensor",
    "fpv_mask": "sensor",
    "bev_map": "sensor",
    "scan": "sensor",
    "odom": "reliable",
    "goal": "latched",
    "route": "latched",
}


def import_rclpy():
    """``rclpy``, or a clear error when no ROS 2 install is sourced."""
    try:
        return importlib.import_module("rclpy")
    except ImportError:
        raise DrlthError(
            "rclpy is not importable: source a ROS 2 install first (e.g. `source "
            "/opt/ros/humble/setup.bash` or jazzy); rclpy is not on PyPI"
        ) from None


def ros_message_class(name: str):
    """The rclpy message class of ``pkg/msg/Type``."""
    pkg, kind, cls = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)


def rclpy_types() -> convert.MessageTypes:
    """:class:`~drlth.deploy.convert.MessageTypes` for rclpy's generated classes
    (unbounded arrays as ``array.array``, fixed ones as numpy)."""
    return convert.MessageTypes(
        get=ros_message_class,
        u8=lambda a: array.array("B", np.ascontiguousarray(a, np.uint8).tobytes()),
        f32=lambda a: array.array("f", np.ascontiguousarray(a, np.float32).tobytes()),
        f64=lambda a: np.ascontiguousarray(a, np.float64).reshape(-1),
    )


def input_topics(robot) -> list[tuple[str, str, str]]:
    """(key, topic name, message type) of the inputs the node subscribes to."""
    from drlth.deploy.config import input_keys

    tp = robot.topics
    keys = [*input_keys(robot), "route"]
    return [(k, getattr(tp, k).name, getattr(tp, k).type) for k in keys]


def make_node(robot, nav=None):
    """The rclpy node driving ``nav`` (a Navigator of ``robot``; built when ``None``)."""
    import_rclpy()
    from rclpy.node import Node
    from rclpy.qos import (
        DurabilityPolicy,
        QoSProfile,
        ReliabilityPolicy,
        qos_profile_sensor_data,
    )

    from drlth.deploy.navigator import Navigator

    qos = {
        "sensor": qos_profile_sensor_data,
        "reliable": QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
        "latched": QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        ),
    }

    class NavigatorNode(Node):
        """Subscribes to the inputs, runs the Navigator at the policy period, publishes."""

        def __init__(self) -> None:
            super().__init__("drlth_navigator")
            self.nav = nav or Navigator(robot)
            self.types = rclpy_types()
            self.stamped = robot.topics.cmd_vel.type.endswith("TwistStamped")
            for key, name, msgtype in input_topics(robot):
                conv = convert.converter(key, msgtype)
                self.create_subscription(
                    ros_message_class(msgtype), name, self._callback(key, conv), qos[QOS_KIND[key]]
                )
            tp = robot.topics
            self.cmd_pub = self.create_publisher(
                ros_message_class(tp.cmd_vel.type), tp.cmd_vel.name, qos["reliable"]
            )
            self.status_pub = self.create_publisher(
                ros_message_class(tp.status.type), tp.status.name, qos["reliable"]
            )
            rate = self.declare_parameter("publish_rate_hz", 20.0).value
            self.create_timer(robot.policy.period_s, self._control)
            self.create_timer(1.0 / float(rate), self._publish)

        def _now(self) -> float:
            return self.get_clock().now().nanoseconds * 1e-9

        def _callback(self, key, conv):
            def cb(msg) -> None:
                try:
                    data = conv(msg)
                except Exception as exc:  # a malformed message: a fault of its source
                    self.nav.fault(SOURCE[key], f"unreadable message: {exc}")
                    self.get_logger().warning(str(exc), throttle_duration_sec=1.0)
                    return
                self.nav.update(data)

            return cb

        def _control(self) -> None:
            cmd = self.nav.step(self._now())
            self.status_pub.publish(convert.status_msg(self.types, cmd))

        def _publish(self) -> None:
            cmd = self.nav.command_for_publish(self._now())
            self.cmd_pub.publish(convert.twist_msg(self.types, cmd, self.stamped, robot.base_frame))

    return NavigatorNode()


def parse_args(argv: list[str]):
    """(robot YAML, onnx or None, the arguments left for rclpy) of the command line
    ``--robot FILE [--onnx FILE] [--ros-args ...]`` (``argv`` without the program name)."""
    import argparse

    p = argparse.ArgumentParser(prog="python3 -m drlth.deploy.ros2", add_help=True)
    p.add_argument("--robot", required=True, help="robot YAML")
    p.add_argument("--onnx", default="", help="exported policy (overrides policy.onnx)")
    known, rest = p.parse_known_args(argv)
    return known.robot, (known.onnx or None), rest


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python3 -m drlth.deploy.ros2 --robot FILE [--onnx FILE] --ros-args ...``."""
    from drlth.deploy.config import load_robot

    argv = sys.argv if argv is None else argv
    path, onnx, rest = parse_args(argv[1:])
    robot = load_robot(path)  # a bad YAML fails before ROS starts
    if onnx:
        robot = replace(robot, policy=replace(robot.policy, onnx=onnx))
    rclpy = import_rclpy()
    rclpy.init(args=[argv[0], *rest])
    node = make_node(robot)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        # a last zero command, so the base does not keep the final velocity
        from drlth.deploy.types import Command, State

        stop = Command(node._now(), 0.0, 0.0, State.ERROR, ("node shutting down",))
        node.cmd_pub.publish(convert.twist_msg(node.types, stop, node.stamped, robot.base_frame))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except DrlthError as exc:
        print(f"drlth: error: {exc}", file=sys.stderr)
        sys.exit(2)
