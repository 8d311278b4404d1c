"""The robot YAML: the examples load; bad keys, types, ranges and topic types are named."""

import pytest
from deploy_helpers import ROOT

from drlth.deploy.config import load_robot
from drlth.errors import ConfigError


def _write(tmp_path, text: str):
    p = tmp_path / "robot.yaml"
    p.write_text(text)
    return p


def test_examples_load():
    sim = load_robot(ROOT / "configs/robot/sim.yaml")
    scout = load_robot(ROOT / "configs/robot/scout.yaml")
    assert sim.footprint[0] == (1.1, 0.75)
    assert [z.type for z in sim.safety.zones] == ["stop", "slowdown", "approach"]
    assert scout.limits.angular_scale == 0.5  # the paper halves w indoors
    assert scout.topics.scan.type == "sensor_msgs/msg/PointCloud2"
    # a relative policy.onnx is resolved next to the YAML file
    assert scout.policy.onnx == str((ROOT / "configs/robot/drlth-town02.onnx").resolve())


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("limitz: {v_max: 1.0}\n", "limitz"),
        ("limits: {v_max: 1.0, vmax: 2}\n", "limits.vmax"),
        (
            "safety: {zones: [{name: a, type: stop, polygon: [[0,0],[1,0],[1,1]],"
            " min_pointz: 3}]}\n",
            "safety.zones[0].min_pointz",
        ),
        ("topics: {scan: {name: /scan, type: sensor_msgs/msg/Imu}}\n", "topics.scan.type"),
        ("limits: {angular_scale: 2.0}\n", "angular_scale"),
        ("limits: {v_max: fast}\n", "limits.v_max"),
        ("safety: {zones: [{name: a, type: brake, polygon: [[0,0],[1,0],[1,1]]}]}\n", "brake"),
        ("safety: {zones: [{name: a, type: stop, polygon: [[0,0],[1,0]]}]}\n", "3 points"),
        ("timeouts: {odom_s: -1}\n", "timeouts.odom_s"),
        ("footprint: [[0, 0], [1, 0]]\n", "footprint"),
        ("topics: {odom: {name: odom, type: nav_msgs/msg/Odometry}}\n", "absolute"),
        ("policy: {providers: [tensorrt, gpu]}\n", "gpu"),
    ],
)
def test_bad_yaml_is_a_named_error(tmp_path, text, needle):
    with pytest.raises(ConfigError) as err:
        load_robot(_write(tmp_path, text))
    assert needle in str(err.value)
    assert "\n" not in str(err.value)


def test_malformed_yaml_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_robot(_write(tmp_path, "limits: {v_max: [1,\n"))
    with pytest.raises(ConfigError, match="not found"):
        load_robot(tmp_path / "nope.yaml")
