"""Eq. 2-10 on scripted trajectories: every term, the 0.9 guard and the refresh period."""

import numpy as np
import pytest

from drlth.envs import make_vec
from drlth.envs.reward import TERMS, RewardConfig, RewardTracker, closest_approach, total
from drlth.errors import ConfigError
from drlth.rl.teacher import PrivilegedTeacher

LITERAL = RewardConfig(d2_mode="per_step")  # Eq. 4 read literally (every step, d_g = distance)


def _step(
    tr,
    d,
    switched=False,
    d_new=None,
    collided=False,
    wrong=False,
    v=0.0,
    w=0.0,
    u=0.0,
    reached=False,
    approach=9.0,
):
    arr = lambda x, dt=np.float64: np.array([x], dt)
    return tr.step(
        arr(d),
        arr(switched, bool),
        arr(d if d_new is None else d_new),
        arr(collided, bool),
        arr(wrong, bool),
        arr(v),
        arr(w),
        arr(u),
        reached=arr(reached, bool),
        approach=arr(approach),
    )


def test_d1_is_progress_since_last_refresh_and_refreshes_every_half_second():
    # control period 0.1 s -> refresh every 5 steps; robot gains 0.15 m per step
    tr = RewardTracker(1, RewardConfig(), control_dt=0.1)
    tr.reset(0, 20.0)
    d = 20.0
    got = []
    for _ in range(7):
        d -= 0.15
        got.append(_step(tr, d)["d1"][0])
    # steps 1..5 measure against d_o = 20.0; after step 5 d_o := 19.25
    np.testing.assert_allclose(got, [0.15, 0.30, 0.45, 0.60, 0.75, 0.15, 0.30], atol=1e-12)


def test_d1_guard_zeroes_large_jumps_both_signs():
    tr = RewardTracker(1, RewardConfig(), control_dt=0.1)
    tr.reset(0, 10.0)
    assert _step(tr, 9.05)["d1"][0] == 0.0  # |0.95| > 0.9 -> 0
    tr.reset(0, 10.0)
    assert _step(tr, 10.91)["d1"][0] == 0.0  # moving away by 0.91 -> guarded too
    tr.reset(0, 10.0)
    assert _step(tr, 10.5)["d1"][0] == pytest.approx(-0.5)


def test_refresh_period_is_in_seconds_not_steps():
    # with a 0.05 s control period the refresh happens after 10 steps (paper's CARLA step)
    tr = RewardTracker(1, RewardConfig(), control_dt=0.05)
    tr.reset(0, 5.0)
    d = 5.0
    vals = []
    for _ in range(11):
        d -= 0.05
        vals.append(_step(tr, d)["d1"][0])
    assert vals[9] == pytest.approx(0.5)  # 10th step still against the first record
    assert vals[10] == pytest.approx(0.05)  # refreshed after the 10th


def test_target_switch_rebases_d_o():
    tr = RewardTracker(1, LITERAL, control_dt=0.1)
    tr.reset(0, 1.0)
    t = _step(tr, 0.4, switched=True, d_new=10.4)
    assert t["d1"][0] == pytest.approx(0.6)
    assert t["d2"][0] == pytest.approx(6 - 12 * 0.4)  # Eq. 4 near the reached target
    assert _step(tr, 10.2)["d1"][0] == pytest.approx(0.2)  # measured from the new target


@pytest.mark.parametrize(
    ("kw", "term", "expected"),
    [
        ({"d": 0.25}, "d2", 3.0),
        ({"d": 0.6}, "d2", 0.0),
        ({"d": 5.0}, "time", -0.1),
        ({"d": 5.0, "collided": True}, "c", -10.0),
        ({"d": 5.0, "wrong": True}, "b", -0.1),
        ({"d": 5.0, "v": 1.5}, "v", 0.1),
        ({"d": 5.0, "v": 0.3}, "v", 0.0),
        ({"d": 5.0, "w": 0.6}, "w", -0.18),
        ({"d": 5.0, "w": 1.0}, "w", -0.5),
        ({"d": 5.0, "u": 1.0}, "u", -0.1),
        ({"d": 5.0, "u": -20.0}, "u", -0.3),
    ],
)
def test_each_term_matches_its_equation(kw, term, expected):
    tr = RewardTracker(1, LITERAL, control_dt=0.1)
    tr.reset(0, kw["d"])
    terms = _step(tr, **kw)
    assert terms[term][0] == pytest.approx(expected)
    assert set(terms) == set(TERMS)
    assert total(terms)[0] == pytest.approx(sum(terms[k][0] for k in TERMS))


def test_bad_config_is_clear():
    with pytest.raises(ConfigError, match="d1_refresh_s"):
        RewardConfig(d1_refresh_s=0.0)


def test_d2_on_reach_pays_eq4_of_the_closest_approach_once():
    tr = RewardTracker(1, RewardConfig(), control_dt=0.1)
    tr.reset(0, 3.0)
    # not reached: nothing, however close (the literal form would pay 6 - 12 * 0.1)
    assert _step(tr, 0.1, reached=False, approach=0.1)["d2"][0] == 0.0
    assert _step(tr, 1.9, switched=True, reached=True, approach=0.25)["d2"][0] == pytest.approx(3.0)
    assert _step(tr, 1.4, reached=True, approach=0.6)["d2"][0] == 0.0  # a 0.6 m miss
    with pytest.raises(ValueError, match="reached and approach"):
        tr.step(*(np.zeros(1),) * 8)


def test_closest_approach_on_the_heading():
    d = np.array([2.0, 2.0, 2.0, 1.5])
    b = np.array([0.0, np.pi / 6, -np.pi / 6, 2.0])  # ahead, ahead left/right, behind
    got = closest_approach(d, np.cos(b), np.sin(b))
    np.testing.assert_allclose(got, [0.0, 1.0, 1.0, 1.5], atol=1e-12)


def _drive_empty_route(cfg_reward, steps=400):
    """Drive one empty-scenario episode by the privileged teacher's pure pursuit."""
    empty = {
        "pedestrians": 0,
        "cyclists": 0,
        "vehicles": 0,
        "parked_cars": 0,
        "barriers": 0,
        "route_length_m": 40.0,
        "route_spread": 0.0,
        "subgoal_max_deviation_m": None,  # subgoals every 10 m only, as counted below
    }
    env = make_vec(
        "DRLTH/Town02-Task1-v0", num_envs=1, seed=3, history=1, scenario=empty, reward=cfg_reward
    )
    env.reset(seed=3)
    teacher = PrivilegedTeacher(env)
    d2, outcome = [], ""
    for _ in range(steps):
        _obs, _r, term, trunc, info = env.step(teacher.act())
        d2.append(float(info["r_d2"][0]))
        if term[0] or trunc[0]:
            outcome = info["final_info"][0]["outcome"]
            break
    env.close()
    return np.array(d2), outcome


def test_an_episode_that_reaches_the_goal_earns_d2_through_the_env():
    d2, outcome = _drive_empty_route({})
    assert outcome == "success"
    # 40 m with subgoals every 10 m: 3 switches + the final goal, each paid once
    paid = np.flatnonzero(d2 > 0)
    assert 2 <= len(paid) <= 4 and paid[-1] == len(d2) - 1  # the last step reached the goal
    assert d2[-1] > 3.0  # the teacher drives at the goal point: a close approach
    assert np.all(d2 <= 6.0)
    # the literal per-step form never pays on the same drive (the bug)
    d2_lit, outcome_lit = _drive_empty_route({"d2_mode": "per_step"})
    assert outcome_lit == "success" and np.all(d2_lit == 0.0)
