"""The Navigator with the exported shipped policy acts as ``drlth eval``'s policy does."""

from dataclasses import replace

import gymnasium
import numpy as np
from deploy_helpers import CHECKPOINT, sim_robot

import drlth.envs  # noqa: F401
from drlth.deploy.navigator import Navigator, OnnxPolicy
from drlth.deploy.simlink import env_inputs
from drlth.deploy.types import State


def test_navigator_equals_the_eval_policy_on_the_same_observations(onnx_path):
    from drlth.policies import load_policy

    env = gymnasium.make("DRLTH/Town02-Task2-v0").unwrapped
    ref = load_policy(CHECKPOINT)
    robot = sim_robot(enabled=False)
    nav = Navigator(robot, OnnxPolicy(onnx_path))
    obs, _ = env.reset(seed=1_000_003)
    ref.reset()
    nav.reset()
    diffs, acts = [], []
    for _ in range(40):
        a_ref = ref.act(obs)
        t = float(env.core.world.time[0])
        for m in env_inputs(env.core, 0, t):
            nav.update(m)
        cmd = nav.step(t)
        assert cmd.state is State.OK
        diffs.append(np.abs(np.array([cmd.v, cmd.w]) - a_ref).max())
        acts.append(a_ref)
        obs, _, term, trunc, _ = env.step(a_ref)
        assert not (term or trunc)
    assert max(diffs) < 1e-4, max(diffs)
    # a policy that moves, so the comparison is not one of zeros
    assert np.asarray(acts)[:, 0].mean() > 0.5


def test_navigator_with_a_bad_model_is_a_clear_error(tmp_path):
    import pytest

    from drlth.errors import CheckpointError, ConfigError

    with pytest.raises(ConfigError, match="policy.onnx"):
        Navigator(sim_robot())
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(CheckpointError, match="cannot load"):
        Navigator(replace(sim_robot(), policy=replace(sim_robot().policy, onnx=str(bad))))


def test_navigator_policy_in_the_eval_loop_equals_the_eval_policy(onnx_path):
    from drlth.deploy.simlink import NavigatorPolicy
    from drlth.policies import load_policy

    env = gymnasium.make("DRLTH/Town02-Task1-v0", extra_obs=("ranges",)).unwrapped
    ref = load_policy(CHECKPOINT)
    nav_off = NavigatorPolicy(Navigator(sim_robot(enabled=False), OnnxPolicy(onnx_path)))
    nav_on = NavigatorPolicy(Navigator(sim_robot(), OnnxPolicy(onnx_path)))
    assert "ranges" in nav_on.obs_keys and "ranges" not in nav_off.obs_keys
    obs, _ = env.reset(seed=1_000_002)
    for p in (ref, nav_off, nav_on):
        p.reset()
    for _ in range(30):
        a = ref.act(obs)
        b = nav_off.act(obs)
        c = nav_on.act(obs)
        assert np.abs(a - b).max() < 1e-4
        assert c[0] <= b[0] + 1e-6  # the layer only ever slows down
        obs, _, term, trunc, _ = env.step(a)
        assert not (term or trunc)
    assert nav_off.states == {"ok": 30}


def test_closed_loop_summary_on_a_short_route(onnx_path):
    from drlth.deploy.simlink import closed_loop

    short = {"route_length_m": 25.0, "route_spread": 0.0, "pedestrians": 0, "cyclists": 0,
             "vehicles": 0, "parked_cars": 0, "barriers": 0}  # fmt: skip
    r = closed_loop(sim_robot(), onnx_path, CHECKPOINT, episodes=2, scenario=short)
    for name in ("eval", "navigator_off", "navigator_on"):
        assert r[name]["episodes"] == 2
        assert r[name]["success"] + r[name]["collision"] + r[name]["timeout"] == 2
    # on an empty 25 m route the shipped policy arrives, with the Navigator as without it
    assert r["eval"]["success"] == 2 and r["same_outcome_off_vs_eval"] == 1.0
    assert abs(r["navigator_off"]["at_s"] - r["eval"]["at_s"]) < 0.5
