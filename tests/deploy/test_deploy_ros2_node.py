"""The ROS 2 node's wiring, on a stand-in ``rclpy`` (no ROS here): subscriptions from the
robot YAML, the control and publish timers, zero on a stalled loop, a last zero on exit.

The stand-in records what the node asks of rclpy; message classes are rosbags' (the same
field names as rclpy's generated ones), so the real conversion code runs."""

import sys
import types

import numpy as np
import pytest
from deploy_helpers import SIM_ROBOT, ScriptedPolicy, sim_robot

from drlth.deploy import convert, ros2
from drlth.deploy.navigator import Navigator
from drlth.deploy.types import Odometry, Scan

TY, STORE = convert.rosbags_types()


class FakeClock:
    def __init__(self):
        self.ns = 0

    def now(self):
        return types.SimpleNamespace(nanoseconds=self.ns)


class FakePublisher:
    def __init__(self, cls, topic):
        self.cls, self.topic, self.sent = cls, topic, []

    def publish(self, msg):
        assert msg.__msgtype__ == self.cls.__msgtype__
        self.sent.append(msg)


class FakeNode:
    clock = FakeClock()

    def __init__(self, name):
        self.name, self.subs, self.pubs, self.timers, self.params = name, {}, {}, [], {}

    def create_subscription(self, cls, topic, cb, qos):
        self.subs[topic] = (cls, cb, qos)

    def create_publisher(self, cls, topic, qos):
        self.pubs[topic] = FakePublisher(cls, topic)
        return self.pubs[topic]

    def create_timer(self, period, cb):
        self.timers.append((period, cb))

    def declare_parameter(self, name, default):
        return types.SimpleNamespace(value=self.params.get(name, default))

    def get_clock(self):
        return self.clock

    def get_logger(self):
        return types.SimpleNamespace(warning=lambda *a, **k: None)

    def destroy_node(self):
        pass


@pytest.fixture
def fake_rclpy(monkeypatch):
    rclpy = types.ModuleType("rclpy")
    node_mod = types.ModuleType("rclpy.node")
    node_mod.Node = type(
        "Node", (FakeNode,), {"__init__": lambda self, n: FakeNode.__init__(self, n)}
    )
    qos = types.ModuleType("rclpy.qos")
    qos.QoSProfile = lambda **kw: dict(kw)
    qos.ReliabilityPolicy = types.SimpleNamespace(RELIABLE="reliable", BEST_EFFORT="best_effort")
    qos.DurabilityPolicy = types.SimpleNamespace(TRANSIENT_LOCAL="transient_local")
    qos.qos_profile_sensor_data = {"reliability": "best_effort", "depth": 5}
    for name, mod in (("rclpy", rclpy), ("rclpy.node", node_mod), ("rclpy.qos", qos)):
        monkeypatch.setitem(sys.modules, name, mod)
    monkeypatch.setattr(ros2, "ros_message_class", lambda name: TY.get(name))
    monkeypatch.setattr(ros2, "rclpy_types", lambda: convert.MessageTypes(get=lambda n: TY.get(n)))
    return rclpy


def _deliver(node, topic, msg):
    cls, cb, _ = node.subs[topic]
    assert msg.__msgtype__ == cls.__msgtype__
    cb(STORE.deserialize_cdr(STORE.serialize_cdr(msg, msg.__msgtype__), msg.__msgtype__))


def _feed(node, ns):
    ones84, ones64 = np.ones((84, 84), np.uint8), np.ones((64, 64), np.uint8)
    scan = Scan(ns * 1e-9, np.full(360, 15.0, np.float32), 0.0, 2 * np.pi / 360, 0.0, 15.0)
    _deliver(node, "/drlth/fpv_mask", convert.image_msg(TY, ns, "b", ones84))
    _deliver(node, "/drlth/bev_map", convert.image_msg(TY, ns, "b", ones64))
    _deliver(node, "/scan", convert.scan_msg(TY, ns, "b", scan))
    _deliver(node, "/odom", convert.odom_msg(TY, ns, "odom", "b", Odometry(0, 0, 0, 0, 0.5, 0)))
    _deliver(node, "/goal_pose", convert.pose_msg(TY, ns, "odom", 20.0, 0.0))


def test_node_subscribes_ticks_publishes_and_stops_on_a_stall(fake_rclpy):
    robot = sim_robot()
    node = ros2.make_node(robot, Navigator(robot, ScriptedPolicy(v=1.0, w=0.4)))
    assert set(node.subs) == {"/drlth/fpv_mask", "/drlth/bev_map", "/scan", "/odom",
                              "/goal_pose", "/drlth/route"}  # fmt: skip
    assert node.subs["/scan"][2]["reliability"] == "best_effort"
    assert node.subs["/goal_pose"][2]["durability"] == "transient_local"
    (p_ctrl, control), (p_pub, publish) = node.timers
    assert p_ctrl == robot.policy.period_s and p_pub == pytest.approx(1 / 20.0)
    cmd_pub, status_pub = node.pubs["/cmd_vel"], node.pubs["/drlth/status"]
    for k in range(3):
        FakeNode.clock.ns = k * 100_000_000
        _feed(node, FakeNode.clock.ns)
        control()
        publish()
    assert convert.twist_values(cmd_pub.sent[-1]) == (1.0, 0.4)
    assert cmd_pub.sent[-1].__msgtype__ == "geometry_msgs/msg/TwistStamped"
    assert '"state": "ok"' in status_pub.sent[-1].data
    # the control loop stops running; the publisher timer goes on and sends zero
    FakeNode.clock.ns = 900_000_000
    publish()
    assert convert.twist_values(cmd_pub.sent[-1]) == (0.0, 0.0)
    # the loop comes back: one stalled tick, then commands again
    FakeNode.clock.ns = 1_000_000_000
    _feed(node, FakeNode.clock.ns)
    control()
    assert '"loop: stalled' in status_pub.sent[-1].data
    FakeNode.clock.ns = 1_100_000_000
    _feed(node, FakeNode.clock.ns)
    control()
    publish()
    assert convert.twist_values(cmd_pub.sent[-1]) == (1.0, 0.4)
    # a malformed mask (other inputs fresh): the node keeps running, zero with the reason
    FakeNode.clock.ns = 1_200_000_000
    _feed(node, FakeNode.clock.ns)
    bad = convert.image_msg(TY, FakeNode.clock.ns, "b", np.ones((80, 84), np.uint8))
    _deliver(node, "/drlth/fpv_mask", bad)
    control()
    publish()
    assert convert.twist_values(cmd_pub.sent[-1]) == (0.0, 0.0)
    assert '"state": "error"' in status_pub.sent[-1].data
    assert "fpv: unreadable message" in status_pub.sent[-1].data
    # valid again: moving again
    FakeNode.clock.ns = 1_300_000_000
    _feed(node, FakeNode.clock.ns)
    control()
    assert '"state": "ok"' in status_pub.sent[-1].data


def test_node_main_spins_and_sends_a_last_zero(fake_rclpy, monkeypatch, onnx_path, tmp_path):
    calls, made = [], []
    fake_rclpy.init = lambda args: calls.append(("init", args))

    def spin(node):
        FakeNode.clock.ns = 0
        _feed(node, 0)
        node.timers[0][1]()  # one control tick
        node.timers[1][1]()  # one publish
        raise KeyboardInterrupt  # Ctrl-C

    fake_rclpy.spin = spin
    fake_rclpy.try_shutdown = lambda: calls.append(("shutdown",))
    real = ros2.make_node
    monkeypatch.setattr(ros2, "make_node", lambda robot: made.append(real(robot)) or made[-1])
    yaml = tmp_path / "robot.yaml"
    yaml.write_text(SIM_ROBOT.read_text())
    argv = ["prog", "--robot", str(yaml), "--onnx", str(onnx_path), "--ros-args", "-p", "x:=1"]
    assert ros2.main(argv) == 0
    assert calls[0] == ("init", ["prog", "--ros-args", "-p", "x:=1"]) and calls[-1] == ("shutdown",)
    sent = made[0].pubs["/cmd_vel"].sent
    assert len(sent) == 2 and convert.twist_values(sent[-1]) == (0.0, 0.0)
    assert convert.twist_values(sent[0])[0] > 0.0  # the shipped policy drove off first
