"""The policy seam (drlth.policies): one load_policy, dispatching on the checkpoint's algorithm."""

import json

import pytest

from drlth import policies
from drlth.checkpoint import checkpoint_algo
from drlth.errors import CheckpointError, ConfigError
from drlth.planners import DWAPlanner, RouteFollower
from drlth.policies import POLICY_LOADERS, load_network, load_policy, make_policy, save_planner


def test_registry_knows_ppo_rgl_and_the_planners():
    assert {"ppo", "rgl", "dwa", "orca", "route"} <= set(POLICY_LOADERS)


def test_dispatch_goes_through_the_registry(tmp_path, monkeypatch):
    ckpt = tmp_path / "ck"
    ckpt.mkdir()
    (ckpt / "state.json").write_text(json.dumps({"algo": "fake-algo"}))
    seen = []

    def loader(path, threads):
        seen.append((path, threads))
        return "the fake policy"

    monkeypatch.setitem(POLICY_LOADERS, "fake-algo", loader)
    assert checkpoint_algo(ckpt) == "fake-algo"
    assert load_policy(ckpt, threads=3) == "the fake policy"
    assert seen == [(ckpt, 3)]


def test_registering_an_algorithm_twice_is_an_error(monkeypatch):
    monkeypatch.setitem(POLICY_LOADERS, "fake-algo", lambda p, t: None)
    with pytest.raises(ConfigError, match="already has a loader"):
        policies.register_policy_loader("fake-algo")(lambda p, t: None)


def test_unknown_algorithm_names_the_known_ones(tmp_path):
    (tmp_path / "config.json").write_text(json.dumps({"algo": "sac"}))
    with pytest.raises(CheckpointError, match="'sac', which has no policy loader; known: dwa"):
        load_policy(tmp_path)


def test_checkpoint_without_algo_is_ppo(tmp_path):
    (tmp_path / "config.json").write_text(json.dumps({"model": {"name": "drlth"}}))
    assert checkpoint_algo(tmp_path) == "ppo"


def test_planner_checkpoint_round_trip(tmp_path):
    out = save_planner("dwa", tmp_path / "dwa-tuned", margin_m=0.25)
    assert json.loads((out / "config.json").read_text())["algo"] == "dwa"
    pol = load_policy(out)
    assert isinstance(pol, DWAPlanner) and pol.config.margin_m == 0.25
    assert isinstance(make_policy("route"), RouteFollower)
    with pytest.raises(ConfigError, match="no_such_key"):
        save_planner("dwa", tmp_path / "bad", no_such_key=1)
    assert not (tmp_path / "bad").exists()


def test_only_ppo_family_networks_export(tmp_path):
    save_planner("orca", tmp_path / "orca")
    with pytest.raises(CheckpointError, match="only PPO-family networks export"):
        load_network(tmp_path / "orca")
