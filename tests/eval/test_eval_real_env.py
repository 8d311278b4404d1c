"""The evaluation protocol on the real environment (drlth.envs), not the toy scene."""

import numpy as np
import pytest

from drlth.eval.runner import EnvSpec, PolicySpec, density_env_id, evaluate, tuning_seeds

pytest.importorskip("gymnasium")

EMPTY = EnvSpec(density_env_id(0.0), town="Town02", density=0.0)
CROWD = EnvSpec(density_env_id(0.2), town="Town02", density=0.2)


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "trajectory"} for r in rows]


def test_same_seeds_same_records_on_the_real_env(tmp_path):
    pol = PolicySpec("planner", "dwa")
    r1, s1 = evaluate(pol, CROWD, episodes=2, workers=1, progress=False)
    r2, s2 = evaluate(pol, CROWD, episodes=2, workers=1, out_dir=tmp_path, progress=False)
    assert _strip(r1) == _strip(r2) and s1 == s2
    assert [r["seed"] for r in r1] == [1_000_000, 1_000_001]
    # a different seed gives a different scene
    r3, _ = evaluate(pol, CROWD, episodes=1, seed_offset=2, workers=1, progress=False)
    assert r3[0]["path_length_m"] != r1[0]["path_length_m"]
    # the trajectory files hold the episode: one row after reset and one per step
    tr = np.genfromtxt(tmp_path / r2[0]["trajectory"], delimiter=",", names=True)
    assert tr.shape[0] == r2[0]["steps"] + 1
    assert tr["t"][-1] == pytest.approx(r2[0]["time_s"])


@pytest.mark.parametrize("name", ["route", "dwa", "orca"])
def test_planner_reaches_goal_on_empty_town02(name):
    rows, s = evaluate(PolicySpec("planner", name), EMPTY, episodes=2, workers=1, progress=False)
    assert s["success"] == 2, [(r["outcome"], r["collision"]) for r in rows]
    # 50 m routes: close to the 2 m/s cruise speed, far inside the time limit
    assert all(r["time_s"] < 50.0 / 1.0 for r in rows)
    assert s["alv"] > 1.0


def test_tuning_seeds_are_disjoint_from_evaluation_seeds():
    tune = tuning_seeds(50)
    assert tune[0] == 990_000 and tune[-1] < 1_000_000
    rows, _ = evaluate(
        PolicySpec("planner", "route"), EMPTY, episodes=1, workers=1, progress=False, split="tuning"
    )
    assert rows[0]["seed"] == 990_000
