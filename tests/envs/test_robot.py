"""The robot's action bounds and footprint come from WorldConfig, for the env and everything
above it (planners, PPO's clipping, the evaluation policy, the teacher, RGL)."""

import math

import numpy as np

from drlth.envs import make_vec, robot
from drlth.sim.world import WorldConfig


def test_constants_are_the_default_world_configs():
    w = WorldConfig()
    assert (robot.V_MIN, robot.V_MAX, robot.W_MIN, robot.W_MAX) == (0.0, w.v_max, -w.w_max, w.w_max)
    assert (robot.HALF_LENGTH, robot.HALF_WIDTH) == (w.robot_length / 2, w.robot_width / 2)
    assert (robot.HALF_LENGTH, robot.HALF_WIDTH) == (1.1, 0.75)  # the paper's 2.2 m x 1.5 m
    low, high = robot.action_limits()
    assert low.tolist() == [0.0, -1.0] and high.tolist() == [2.0, 1.0]


def test_footprint_distance_takes_another_box():
    assert robot.footprint_distance(3.1, 0.0, 0, 0, 0) == 2.0
    assert math.isclose(robot.footprint_distance(3.1, 0.0, 0, 0, 0, half_length=0.1), 3.0)


def test_env_bounds_follow_its_world_config_everywhere():
    from drlth.planners.base import clip_action
    from drlth.rl.ppo import action_bounds
    from drlth.rl.teacher import make_teacher

    env = make_vec("DRLTH/Town02-Task1-v0", num_envs=1, seed=0, world={"v_max": 1.2, "w_max": 0.5})
    try:
        space = env.single_action_space
        np.testing.assert_array_equal(space.low, np.float32([0.0, -0.5]))
        np.testing.assert_array_equal(space.high, np.float32([1.2, 0.5]))
        low, high = action_bounds(env)
        np.testing.assert_array_equal(low, space.low)
        np.testing.assert_array_equal(high, space.high)
        low0, high0 = action_bounds(None)  # an env without a space: the default robot's
        assert high0.tolist() == [2.0, 1.0]
        a = make_teacher(env).act()
        assert 0.0 <= a[0, 0] <= np.float32(1.2) and abs(a[0, 1]) <= 0.5
    finally:
        env.close()
    assert clip_action(5.0, -3.0).tolist() == [2.0, -1.0]
