"""The toy scene is a registered env id (DRLTH/Toy-v0) that the evaluation runner makes like
any other."""

import gymnasium
import numpy as np
import pytest

import drlth.envs  # noqa: F401  (registers the ids)
from drlth.envs.toy import TOY_ENV_ID, ToyScene, ToySceneConfig
from drlth.errors import ConfigError
from drlth.eval.runner import EnvSpec, make_env


def test_toy_is_registered_with_its_config_as_keywords():
    env = gymnasium.make(TOY_ENV_ID, n_pedestrians=2, goal_distance_m=12.0).unwrapped
    assert isinstance(env, ToyScene) and env.config == ToySceneConfig(
        n_pedestrians=2, goal_distance_m=12.0
    )
    obs, info = env.reset(seed=3)
    assert set(obs) == {"velocity", "goal", "ranges", "agents"}
    assert all(env.observation_space[k].contains(v) for k, v in obs.items())
    _, _, _, _, info = env.step(np.array([5.0, 0.0], np.float32))
    assert info["action_clipped"] and info["v"] == 2.0  # the robot's bound


def test_the_runner_makes_it_and_rejects_unknown_keys():
    env = make_env(EnvSpec(TOY_ENV_ID, kwargs={"n_static": 1}), ("goal", "ranges", "agents"))
    assert isinstance(env, ToyScene) and env.config.n_static == 1
    with pytest.raises(ConfigError, match="toy.bogus"):
        make_env(EnvSpec(TOY_ENV_ID, kwargs={"bogus": 1}), ())
