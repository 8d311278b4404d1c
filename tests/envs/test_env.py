"""The Gymnasium environments: checker, spaces, determinism, vector == singles, bad input."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import drlth.envs as envs
from drlth.envs import ENV_IDS, make, make_vec
from drlth.errors import ConfigError, SensorDataError, SpawnError


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env_passes_on_every_registered_id(env_id):
    env = gym.make(env_id).unwrapped
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)


def _rollout(env, seed, n, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    obs, _ = env.reset(seed=seed)
    poses, rewards, frames = [], [], []
    for _ in range(n):
        a = np.array([rng.uniform(0, 2), rng.uniform(-1, 1)], np.float32)
        obs, r, term, trunc, info = env.step(a)
        poses.append(info["pose"])
        rewards.append(r)
        frames.append(obs["bev"][-1].copy())
        if term or trunc:
            obs, _ = env.reset()
    return np.array(poses), np.array(rewards), np.array(frames)


def test_same_seed_same_trajectory_and_different_seed_differs():
    a = _rollout(make("DRLTH/Town02-Task2-v0", history=1), 11, 40)
    b = _rollout(make("DRLTH/Town02-Task2-v0", history=1), 11, 40)
    c = _rollout(make("DRLTH/Town02-Task2-v0", history=1), 12, 40)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.allclose(a[0][:5], c[0][:5])


@pytest.mark.parametrize(
    "env_id, E, n",
    [
        ("DRLTH/Town02-Task1-v0", 3, 60),
        # crowded: resets while other envs have blocked pedestrians (a reset once
        # redrew their goals, and env 3 left the single-env trajectory at step 224)
        ("DRLTH/Density-0.3-v0", 8, 230),
    ],
)
def test_vector_env_equals_single_envs_step_for_step(env_id, E, n):
    seed = 5
    rng = np.random.default_rng(0)
    actions = np.stack([rng.uniform([0, -1], [2, 1], size=(E, 2)) for _ in range(n)])
    venv = make_vec(env_id, E, history=2)
    vobs, _ = venv.reset(seed=seed)
    singles = [make(env_id, history=2) for _ in range(E)]
    sobs = [s.reset(seed=seed + i)[0] for i, s in enumerate(singles)]
    for i in range(E):
        for k in vobs:
            np.testing.assert_array_equal(vobs[k][i], sobs[i][k])
    for t in range(n):
        vobs, vr, vterm, vtrunc, vinfo = venv.step(actions[t])
        for i, s in enumerate(singles):
            o, r, term, trunc, info = s.step(actions[t, i])
            assert r == vr[i] and term == vterm[i] and trunc == vtrunc[i]
            np.testing.assert_array_equal(info["pose"], vinfo["pose"][i])
            if term or trunc:
                final = vinfo["final_obs"][i]
                for k in o:
                    np.testing.assert_array_equal(o[k], final[k])
                o, _ = s.reset()
            for k in o:
                np.testing.assert_array_equal(o[k], vobs[k][i])


def test_actions_clipped_and_reported_nan_refused():
    env = make("DRLTH/Town02-Task1-v0", history=1, world={"actuator": "ideal"})
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([5.0, -3.0], np.float32))
    assert info["action_clipped"] and info["v"] == 2.0 and info["w"] == -1.0
    _, _, _, _, info = env.step(np.array([1.0, 0.0], np.float32))
    assert not info["action_clipped"]
    with pytest.raises(SensorDataError, match="NaN"):
        env.step(np.array([np.nan, 0.0], np.float32))


def test_info_reports_every_reward_term_and_total():
    env = make("DRLTH/Town02-Task1-v0", history=1)
    env.reset(seed=2)
    _, r, _, _, info = env.step(np.array([1.0, 0.2], np.float32))
    terms = [info[f"r_{k}"] for k in ("d1", "d2", "time", "c", "b", "v", "w", "u")]
    assert r == pytest.approx(sum(terms))
    assert info["r_time"] == pytest.approx(-0.1)
    # the actuator: from standstill, v is capped by the acceleration limit, w lags
    cfg = env.unwrapped.world.config
    assert info["v"] == pytest.approx(cfg.accel_v * cfg.control_dt)
    assert info["w"] == pytest.approx(0.2 * (1 - np.exp(-cfg.control_dt / cfg.actuator_tau_s)))
    assert info["r_w"] == pytest.approx(-0.5 * info["w"] ** 2, rel=1e-5)
    # Eq. 10's u is the robot's own acceleration, 1.5 m/s^2 here (the command asked 10)
    assert info["r_u"] == pytest.approx(-min(0.3, 0.1 * (info["v"] / 0.1) ** 2))


def test_history_is_padded_with_the_first_frame():
    env = make("DRLTH/Town02-Task1-v0", history=6)
    obs, _ = env.reset(seed=4)
    for k in ("fpv", "bev"):
        assert all(np.array_equal(obs[k][0], obs[k][i]) for i in range(6))
    obs2, *_ = env.step(np.array([2.0, 0.5], np.float32))
    np.testing.assert_array_equal(obs2["bev"][:5], obs["bev"][1:])


def test_extra_observations_in_space():
    env = make("DRLTH/Town02-Task2-v0", extra_obs=("ranges", "agents"))
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["ranges"].shape == (360,) and obs["agents"].shape == (32, 7)
    valid = obs["agents"][:, 6] > 0
    d = np.hypot(obs["agents"][valid, 0], obs["agents"][valid, 1])
    assert np.all(d <= 15.0) and np.all(np.diff(d) >= 0)


def test_unknown_id_and_bad_config_are_clear():
    with pytest.raises(ConfigError, match="unknown environment id"):
        make("DRLTH/Town05-Task1-v0")
    with pytest.raises(ConfigError, match="unknown config key"):
        make("DRLTH/Town02-Task1-v0", world={"gravity": 9.81})
    with pytest.raises(ConfigError, match="weather"):
        make("DRLTH/Town02-Task1-v0", weather="snow")
    with pytest.raises(ConfigError, match="pedestrians"):
        make("DRLTH/Town02-Task1-v0", scenario={"pedestrians": -1})


def test_crowd_that_does_not_fit_is_a_clear_error():
    env = make(
        "DRLTH/Density-0.5-v0", scenario={"pedestrians": 300}, world={"max_spawn_attempts": 50}
    )
    with pytest.raises(SpawnError, match="does not fit"):
        env.reset(seed=0)


def test_density_levels_have_the_papers_counts():
    for rho, n in [(0.0, 0), (0.1, 3), (0.3, 9), (0.5, 15)]:
        env = make(f"DRLTH/Density-{rho:.1f}-v0")
        env.reset(seed=0)
        assert int(env.world.ped_active[0].sum()) == n


def test_rgb_render_has_panels():
    env = make("DRLTH/Town02-Task1-v0", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.shape[1] > img.shape[0]
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 4


def test_envs_module_has_gymnasium_vector_entry_point():
    venv = gym.make_vec(
        "DRLTH/Town02-Task1-v0", num_envs=2, vectorization_mode="vector_entry_point"
    )
    obs, _ = venv.reset(seed=0)
    assert obs["bev"].shape == (2, 6, 64, 64)
    assert envs.ENV_IDS
