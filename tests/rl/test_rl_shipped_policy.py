"""The shipped policy (checkpoints/drlth-town02) loads without pickle and drives."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from drlth.envs import make
from drlth.policies import load_policy

SHIPPED = Path(__file__).resolve().parents[2] / "checkpoints" / "drlth-town02"


def test_shipped_policy_acts_inside_the_bounds_on_random_observations():
    pol = load_policy(SHIPPED)
    rng = np.random.default_rng(0)
    pol.reset()
    for _ in range(8):
        obs = {
            "fpv": rng.integers(0, 2, (1, 84, 84), dtype=np.uint8),
            "bev": rng.integers(0, 2, (1, 64, 64), dtype=np.uint8),
            "velocity": rng.uniform([0, -1], [2, 1]).astype(np.float32),
            "goal": np.array([rng.uniform(0, 15), 1.0, 0.0], np.float32),
        }
        a = pol.act(obs)
        assert a.shape == (2,) and np.all(np.isfinite(a))
        assert 0.0 <= a[0] <= 2.0 and -1.0 <= a[1] <= 1.0


@pytest.mark.parametrize("seed", [990010])
def test_shipped_policy_drives_a_turning_route_to_its_goal(seed):
    # A route with a right turn at a junction (the route follower cuts it through the kerb);
    # the crowd is removed, so only the learned road following is tested. An untrained
    # network of the same architecture leaves the road.
    empty = {"pedestrians": 0, "cyclists": 0, "vehicles": 0, "parked_cars": 0, "barriers": 0}
    env = make("DRLTH/Town02-Task1-v0", scenario=empty)
    pol = load_policy(SHIPPED)
    obs, _ = env.reset(seed=seed)
    pol.reset()
    info = {}
    for _ in range(2000):
        obs, _, term, trunc, info = env.step(pol.act(obs))
        if term or trunc:
            break
    env.close()
    assert info.get("outcome") == "success", info.get("collision")
