"""Property: observations stay in their space and free of NaN under random states and actions."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drlth.envs import make

_ENVS = {}


def _env(env_id):
    if env_id not in _ENVS:
        _ENVS[env_id] = make(env_id, history=2, extra_obs=("ranges", "agents"), weather="random")
    return _ENVS[env_id]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    env_id=st.sampled_from(
        ["DRLTH/Town02-Task2-v0", "DRLTH/Town07-Task1-v0", "DRLTH/Density-0.5-v0"]
    ),
    seed=st.integers(0, 2**31 - 1),
    actions=st.lists(
        st.tuples(st.floats(-5, 5, allow_nan=False), st.floats(-5, 5, allow_nan=False)),
        min_size=1,
        max_size=25,
    ),
)
def test_observations_in_space_and_finite(env_id, seed, actions):
    env = _env(env_id)
    obs, _ = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    for a in actions:
        obs, r, term, trunc, info = env.step(np.array(a, np.float32))
        assert env.observation_space.contains(obs), {k: v.dtype for k, v in obs.items()}
        for k, v in obs.items():
            assert np.isfinite(v).all(), k
            if k in ("fpv", "bev"):
                assert set(np.unique(v)) <= {0, 1}
        assert np.isfinite(r)
        assert info["collision"] in ("", "pedestrian", "cyclist", "vehicle", "static", "offroad")
        if term or trunc:
            obs, _ = env.reset()
