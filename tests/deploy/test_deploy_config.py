"""The robot YAML: the examples load; bad keys, types, ranges and topic types are named."""

import numpy as np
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
        ("goal: {subgoal_max_deviation_m: 0}\n", "goal.subgoal_max_deviation_m"),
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


def test_a_route_is_cut_into_subgoals_as_the_simulator_cuts_it():
    """Every 10 m on straight road, more in a turn (``goal.subgoal_max_deviation_m``), the
    rule of the simulator's scenarios; ``null`` gives every 10 m only."""
    from drlth.deploy.config import GoalConfig
    from drlth.deploy.navigator import _subgoals

    th = np.linspace(0.0, 0.5 * np.pi, 12)
    turn = np.stack([30.0 + 7.0 * np.sin(th), 7.0 * (1.0 - np.cos(th))], axis=1)
    route = np.concatenate([[[0.0, 0.0]], turn, [[37.0, 37.0]]])  # 30 m, a 7 m turn, 26 m
    plain = _subgoals(route, 10.0)
    curved = _subgoals(route, 10.0, GoalConfig().subgoal_max_deviation_m)
    np.testing.assert_array_equal(plain[-1], route[-1])
    np.testing.assert_array_equal(curved[-1], route[-1])
    assert len(curved) > len(plain)
    for g in plain:  # the 10 m subgoals all stay
        assert np.min(np.hypot(*(curved - g).T)) < 1e-9
    # the legs to the subgoals keep within 0.5 m of the turn (densely sampled arc)
    arc = np.stack(
        [
            30.0 + 7.0 * np.sin(np.linspace(0, np.pi / 2, 400)),
            7.0 * (1.0 - np.cos(np.linspace(0, np.pi / 2, 400))),
        ],
        axis=1,
    )

    def off_legs(goals, p):  # distance of a point from the legs start -> subgoals
        legs = np.concatenate([[[0.0, 0.0]], goals])
        a, b = legs[:-1], legs[1:]
        d = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d), 0, 1)
        return np.min(np.hypot(*(a + t[:, None] * d - p).T))

    assert max(off_legs(plain, p) for p in arc) > 1.0  # 10 m legs cut the turn's corner
    assert max(off_legs(curved, p) for p in arc) < 0.55  # 0.5 m on the 12-point polyline
    with pytest.raises(ConfigError, match="subgoal_max_deviation_m"):
        GoalConfig(subgoal_max_deviation_m=-1.0)
    assert GoalConfig(subgoal_max_deviation_m=None).subgoal_max_deviation_m is None
