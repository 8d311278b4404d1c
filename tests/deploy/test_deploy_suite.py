"""The safety suite, fast version: a few scenes of each hazard, layer on and off."""

import json
import math

from deploy_helpers import sim_robot

from drlth.cli.main import main
from drlth.deploy.suite import HAZARDS, SuiteConfig, build_scenes, run_scenes, safety_suite


def test_scenes_are_reproducible_and_cover_every_hazard():
    cfg = SuiteConfig(scenes=8, seed=3)
    w1, s1 = build_scenes(cfg)
    w2, s2 = build_scenes(cfg)
    assert [s["hazard"] for s in s1] == list(HAZARDS) * 2
    assert s1 == s2
    assert (w1.robot_pose == w2.robot_pose).all() and (w1.robot_v == 2.0).all()


def test_layer_on_never_collides_where_stopping_was_possible():
    cfg = SuiteConfig(scenes=12, seed=1)
    r = safety_suite(cfg, sim_robot())
    assert r["scenes"] == 12
    # the unsafe driver hits every static hazard, and the layer stops before each of them
    for row in r["rows"]:
        if row["hazard"] in ("car", "wall"):
            assert row["off_collision"] == "static" and row["on_collision"] == ""
            assert row["stoppable"]
    assert r["layer_off_collisions"] >= 6
    assert r["layer_on_collisions_stoppable"] == 0
    for row in r["rows"]:  # a collision of the layer is one the oracle had too, or at rest
        if row["on_collision"]:
            assert not row["stoppable"] or row["on_hit_while_stopped"]
    assert r["layer_on_collisions"] == sum(bool(row["on_collision"]) for row in r["rows"])


def test_a_layer_without_zones_does_not_protect():
    # the suite must be able to fail: with no zones the layer passes the unsafe command
    cfg = SuiteConfig(scenes=4, seed=1)
    on = run_scenes(cfg, "on", sim_robot(zones=()))
    off = run_scenes(cfg, "off")
    assert [o["collision"] for o in on] == [o["collision"] for o in off]
    assert sum(bool(o["collision"]) for o in on) >= 2
    assert all(math.isfinite(o["v_at_contact"]) for o in on if o["collision"])


def test_cli_json(capsys):
    assert main(["deploy", "safety-suite", "--scenes", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenes"] == 4 and "rows" not in out
    assert out["layer_on_collisions_stoppable"] == 0
    assert main(["deploy", "safety-suite", "--scenes", "2"]) == 2  # fewer than the hazards
