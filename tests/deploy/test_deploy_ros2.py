"""The ROS 2 adapter's pure-Python parts, with rosbags' message types (no ROS here)."""

import ast
import math

import numpy as np
import pytest
from deploy_helpers import ROOT, sim_robot

from drlth.deploy import convert
from drlth.deploy.ros2 import QOS_KIND, import_rclpy, input_topics
from drlth.deploy.types import Command, Odometry, Scan, State
from drlth.errors import DrlthError, SensorDataError

TY, STORE = convert.rosbags_types()


def roundtrip(msg):
    """Serialise and parse back, as a bag or the wire would."""
    t = msg.__msgtype__
    return STORE.deserialize_cdr(STORE.serialize_cdr(msg, t), t)


def test_masks_scan_odom_goal_roundtrip():
    mask = (np.arange(84 * 84).reshape(84, 84) % 3 == 0).astype(np.uint8)
    m = convert.fpv_from_image(roundtrip(convert.image_msg(TY, 1_500_000_000, "base", mask)))
    assert m.stamp == 1.5 and (m.mask == mask).all()
    scan = Scan(2.0, np.linspace(1, 15, 360).astype(np.float32), -math.pi, 0.0175, 0.1, 15.0)
    s = convert.scan_from_msg(roundtrip(convert.scan_msg(TY, 2_000_000_000, "laser", scan)))
    assert (s.ranges == scan.ranges).all() and s.angle_min == pytest.approx(-math.pi)
    o = Odometry(3.0, 12.5, -4.25, 2.9, 1.25, -0.5)
    back = convert.odom_from_msg(roundtrip(convert.odom_msg(TY, 3_000_000_000, "odom", "b", o)))
    assert (back.x, back.y, back.v, back.w) == (12.5, -4.25, 1.25, -0.5)
    assert back.yaw == pytest.approx(2.9, abs=1e-12)
    g = convert.goal_from_msg(roundtrip(convert.pose_msg(TY, 5, "odom", 7.0, 8.0)))
    assert (g.x, g.y) == (7.0, 8.0) and g.stamp == 5e-9


def test_mask_errors_are_clear():
    bad = convert.image_msg(TY, 0, "b", np.zeros((60, 84), np.uint8))
    with pytest.raises(SensorDataError, match="expected 84 x 84, got 60 x 84"):
        convert.fpv_from_image(bad)
    rgb = convert.image_msg(TY, 0, "b", np.zeros((84, 84), np.uint8))
    rgb.encoding = "rgb8"
    with pytest.raises(SensorDataError, match="mono8"):
        convert.fpv_from_image(rgb)


def test_pointcloud2_xyz_with_padding():
    pf = TY.get("sensor_msgs/msg/PointField")
    pts = np.array([[1.0, 2.0, 3.0], [-4.0, 5.5, 0.25]], np.float32)
    step = 16  # x, y, z, then 4 bytes of intensity
    raw = np.zeros((2, step), np.uint8)
    raw[:, :12] = pts.view(np.uint8).reshape(2, 12)
    msg = TY.get("sensor_msgs/msg/PointCloud2")(
        header=convert.header(TY, 10, "velodyne"), height=1, width=2,
        fields=[pf(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")],
        is_bigendian=False, point_step=step, row_step=2 * step, data=raw.reshape(-1),
        is_dense=True,
    )  # fmt: skip
    cloud = convert.cloud_from_msg(roundtrip(msg))
    assert np.array_equal(cloud.points, pts)
    msg.fields = msg.fields[:2]
    with pytest.raises(SensorDataError, match="x, y, z"):
        convert.cloud_from_msg(msg)


def test_occupancy_grid_and_path():
    info = TY.get("nav_msgs/msg/MapMetaData")(
        map_load_time=convert.ns_to_stamp(TY, 0), resolution=0.47, width=64, height=64,
        origin=convert.pose_msg(TY, 0, "b", 0, 0).pose,
    )  # fmt: skip
    occ = np.full((64, 64), 100, np.int8)
    occ[0, :] = 0  # the grid's first row (nearest its origin) is free
    grid = TY.get("nav_msgs/msg/OccupancyGrid")(
        header=convert.header(TY, 0, "base"), info=info, data=occ.reshape(-1)
    )
    bev = convert.bev_from_msg(roundtrip(grid))
    assert bev.grid[63].all() and bev.grid[:63].sum() == 0  # flipped: row 0 is ahead
    path = TY.get("nav_msgs/msg/Path")(
        header=convert.header(TY, 0, "odom"),
        poses=[convert.pose_msg(TY, 0, "odom", float(x), 0.0) for x in range(5)],
    )
    route = convert.route_from_msg(roundtrip(path))
    assert route.points.shape == (5, 2) and route.points[-1, 0] == 4.0


def test_twist_and_status():
    cmd = Command(1.25, 0.5, -0.2, State.LIMITED, ("safety: slowdown x",), policy=(1.0, -0.4))
    st = roundtrip(convert.twist_msg(TY, cmd, stamped=True))
    assert convert.twist_values(st) == (0.5, -0.2) and convert.stamp_s(st.header) == 1.25
    assert convert.twist_values(roundtrip(convert.twist_msg(TY, cmd, stamped=False))) == (0.5, -0.2)
    import json

    status = json.loads(roundtrip(convert.status_msg(TY, cmd)).data)
    assert status["state"] == "limited" and status["policy"] == [1.0, -0.4]


def test_node_topics_and_qos():
    keys = [k for k, _, _ in input_topics(sim_robot())]
    assert keys == ["fpv_mask", "bev_map", "scan", "odom", "goal", "route"]
    assert "scan" not in [k for k, _, _ in input_topics(sim_robot(enabled=False))]
    assert set(keys) <= set(QOS_KIND)
    for key, _, msgtype in input_topics(sim_robot()):
        assert callable(convert.converter(key, msgtype))


def test_rclpy_is_lazy_and_its_absence_is_a_clear_error():
    try:
        import rclpy  # noqa: F401
    except ImportError:
        with pytest.raises(DrlthError, match="source a ROS 2 install"):
            import_rclpy()
    else:  # a machine with ROS 2: the import works
        assert import_rclpy() is not None


def test_launch_file_parses_and_names_the_module():
    src = (ROOT / "launch" / "drlth_navigator.launch.py").read_text()
    tree = ast.parse(src)
    assert any(
        isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description"
        for n in tree.body
    )
    assert '"drlth.deploy.ros2"' in src and '"--robot"' in src and '"--ros-args"' in src


def test_command_line_of_the_node():
    from drlth.deploy.ros2 import parse_args

    robot, onnx, rest = parse_args(
        ["--robot", "r.yaml", "--onnx", "", "--ros-args", "-p", "publish_rate_hz:=10.0"]
    )
    assert (robot, onnx, rest) == ("r.yaml", None, ["--ros-args", "-p", "publish_rate_hz:=10.0"])
    assert parse_args(["--robot", "r.yaml", "--onnx", "m.onnx"])[1] == "m.onnx"


def test_node_main_checks_the_yaml_before_ros(tmp_path):
    from drlth.deploy.ros2 import main
    from drlth.errors import ConfigError

    with pytest.raises(ConfigError, match="not found"):
        main(["prog", "--robot", str(tmp_path / "none.yaml")])


def test_node_subscribes_to_the_camera_and_cloud_with_learned_perception():
    from dataclasses import replace

    from drlth.deploy.config import Topic

    r = sim_robot()
    r = replace(
        r,
        topics=replace(r.topics, scan=Topic("/points", "sensor_msgs/msg/PointCloud2")),
        policy=replace(r.policy, perception="learned", erfnet="e.onnx", bevnet="b.onnx"),
    )
    topics = input_topics(r)
    assert [k for k, _, _ in topics] == ["camera", "scan", "odom", "goal", "route"]
    assert ("scan", "/points", "sensor_msgs/msg/PointCloud2") in topics
    assert QOS_KIND["camera"] == "sensor"
    for key, _, msgtype in topics:
        assert callable(convert.converter(key, msgtype))
