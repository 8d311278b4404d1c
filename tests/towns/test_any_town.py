"""Any imported town works in every command: scaled tasks, route capacity, scenario files.

The towns are two small hand-written OpenDRIVE files in ``tests/data/towns``:
``ring.xodr`` (a 60 m x 40 m ring, one lane each way, sidewalks, a junction that
closes the loop) and ``stub.xodr`` (one straight 20 m road, too small for a task).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from drlth.cli.main import main
from drlth.errors import ConfigError, SpawnError
from drlth.sim.scenario import TABLE_I, sample_route, task_scenario
from drlth.sim.towns import (
    REFERENCE_LANE_LENGTH_M,
    lane_length_outside_junctions,
    longest_route_m,
)

DATA = Path(__file__).resolve().parents[1] / "data" / "towns"
COUNTS = ("pedestrians", "cyclists", "vehicles", "parked_cars", "barriers")


@pytest.fixture(scope="module")
def map_dir(tmp_path_factory):
    """A user map directory holding Ring and Stub, imported through the CLI."""
    root = tmp_path_factory.mktemp("drlth-data")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DRLTH_DATA_DIR", str(root))
        for name, file in (("Ring", "ring.xodr"), ("Stub", "stub.xodr")):
            assert main(["maps", "import", str(DATA / file), "--name", name]) == 0
        yield root


@pytest.fixture()
def towns(map_dir, monkeypatch):
    monkeypatch.setenv("DRLTH_DATA_DIR", str(map_dir))
    return map_dir


def _write(path: Path, data: dict) -> str:
    path.write_text(yaml.safe_dump(data))
    return str(path)


# ------------------------------------------------------------------ the rule


def test_ring_converts_to_a_loop_with_a_junction(towns):
    from drlth.maps import load_town

    ring = load_town("Ring")
    assert ring.num_lanes == 4 and int(np.sum(ring.lane_in_junction)) == 2
    # lane centres 1.75 m either side of road 1: 110 m of lines plus three quarter circles
    # of radius 10 -+ 1.75 m; the closing road (10 m + a quarter circle) is a junction
    expect = 2 * 110.0 + 3 * (math.pi / 2) * 20.0
    assert lane_length_outside_junctions(ring) == pytest.approx(expect, abs=0.05)
    assert longest_route_m(ring) == math.inf  # the ring is a cycle
    assert longest_route_m(load_town("Stub")) == pytest.approx(20.0, abs=1e-3)


def test_reference_length_is_the_packaged_town02():
    from drlth.maps.registry import PACKAGED_DIR
    from drlth.maps.town import load_npz

    town02 = load_npz(PACKAGED_DIR / "Town02.npz", "Town02")
    assert lane_length_outside_junctions(town02) == pytest.approx(REFERENCE_LANE_LENGTH_M, abs=0.01)


def test_scaled_counts_on_the_ring(towns):
    # q = (314.25 / 2112.43) ** (1/4) = 0.6210; Task 1: 127.32 m * q = 79.07 m, Task 2:
    # 184.01 m * q = 114.28 m; counts = round(Town02's * q), at least 1
    expect = {
        1: (79.07, dict(pedestrians=3, cyclists=1, vehicles=3, parked_cars=2, barriers=1)),
        2: (114.28, dict(pedestrians=29, cyclists=5, vehicles=7, parked_cars=5, barriers=2)),
    }
    for task, (length, counts) in expect.items():
        sc, ref = task_scenario("Ring", task), task_scenario("Town02", task)
        assert sc.town == "Ring"
        assert sc.route_length_m == pytest.approx(length, abs=0.01)
        assert {k: getattr(sc, k) for k in COUNTS} == counts
        # everything else is Town02's
        back = {k: getattr(ref, k) for k in (*COUNTS, "town", "route_length_m")}
        assert dataclasses.replace(sc, **back) == ref
    # the packaged towns keep Table I
    sc = task_scenario("Town03", 2)
    assert (sc.pedestrians, sc.cyclists, sc.vehicles, sc.route_length_m) == TABLE_I[("Town03", 2)]


def test_a_small_town_gets_the_shortest_task(towns):
    # Stub hosts 20 m: 0.75 * 20 / 1.2 = 12.5 m < 20 m, so the mean route is 20 m
    sc = task_scenario("Stub", 2)
    assert sc.route_length_m == 20.0
    f = 20.0 / TABLE_I[("Town02", 2)][3]
    assert sc.pedestrians == round(46 * f) == 5 and sc.cyclists == 1 and sc.barriers == 1


# ------------------------------------------------------------ longest route


def _fake_town(lengths, succ_lists, junction):
    offsets = np.concatenate([[0], np.cumsum([len(s) for s in succ_lists])])
    flat = [b for s in succ_lists for b in s]
    return SimpleNamespace(
        name="fake",
        lane_length=np.asarray(lengths, np.float32),
        lane_in_junction=np.asarray(junction, bool),
        succ_offsets=np.asarray(offsets, np.int32),
        succ=np.asarray(flat, np.int32),
    )


def _longest_by_enumeration(town) -> float:
    """Every path from every start lane, one by one (small acyclic graphs only)."""
    length = np.asarray(town.lane_length, np.float64)
    starts = np.nonzero(~town.lane_in_junction & (town.lane_length > 5.0))[0]
    best = 0.0
    stack = [(int(k), float(length[k])) for k in starts]
    while stack:
        k, acc = stack.pop()
        nxt = town.succ[town.succ_offsets[k] : town.succ_offsets[k + 1]]
        if len(nxt) == 0:
            best = max(best, acc)
        stack += [(int(b), acc + float(length[b])) for b in nxt]
    return best


def test_longest_route_matches_path_enumeration():
    rng = np.random.default_rng(0)
    for _ in range(60):
        n = int(rng.integers(2, 9))
        lengths = rng.uniform(1.0, 40.0, n)
        # edges only forward in a random order: acyclic
        order = rng.permutation(n)
        rank = np.empty(n, int)
        rank[order] = np.arange(n)
        succ = [[b for b in range(n) if rank[b] > rank[a] and rng.random() < 0.4] for a in range(n)]
        junction = rng.random(n) < 0.3
        town = _fake_town(lengths, succ, junction)
        assert longest_route_m(town) == pytest.approx(_longest_by_enumeration(town), rel=1e-6)
        # one back edge from the last lane of the longest chain makes it unbounded if reachable
        a, b = int(order[-1]), int(order[0])
        succ[a].append(b)
        looped = _fake_town(lengths, succ, junction)
        reach = {int(k) for k in np.nonzero(~junction & (lengths > 5.0))[0]}
        todo = list(reach)
        while todo:
            for c in succ[todo.pop()]:
                if c not in reach:
                    reach.add(c)
                    todo.append(c)
        cyclic = a in reach and a in _reachable_from(b, succ)
        assert (longest_route_m(looped) == math.inf) == cyclic


def _reachable_from(k, succ):
    seen, todo = {k}, [k]
    while todo:
        for c in succ[todo.pop()]:
            if c not in seen:
                seen.add(c)
                todo.append(c)
    return seen


# ------------------------------------------------------------ too small


def test_too_small_town_is_a_clear_error(towns, capsys):
    from drlth.envs import make
    from drlth.maps import load_town

    rc = main(["sim", "info", "--town", "Stub", "--task", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "cannot host routes of 24.0 m" in err
    assert "the longest route its lane graph can host is 20.0 m" in err
    with pytest.raises(SpawnError, match="longest route its lane graph can host is 20.0 m"):
        make("DRLTH/Stub-Task2-v0")
    with pytest.raises(SpawnError, match="no route of 30.0 m fits on Stub.*20.0 m"):
        sample_route(load_town("Stub"), np.random.default_rng(0), 30.0, 10.0)


def test_train_refuses_too_small_town_before_making_a_run(towns, tmp_path, capsys):
    cfg = _write(tmp_path / "t.yaml", _TINY_TRAIN)
    out = tmp_path / "run"
    assert main(["train", cfg, "--town", "Stub", "--out", str(out)]) == 2
    assert "longest route its lane graph can host is 20.0 m" in capsys.readouterr().err
    assert not out.exists()
    density = dict(_TINY_TRAIN, curriculum={"stages": ["DRLTH/Density-0.1-v0"]})
    assert main(["train", _write(tmp_path / "d.yaml", density), "--town", "Ring"]) == 2
    assert "names no town and task" in capsys.readouterr().err


# ------------------------------------------------------------ scenario files


def test_scenario_file_overrides_a_field_and_rejects_unknown_keys(towns, tmp_path, capsys):
    f = _write(tmp_path / "s.yaml", {"pedestrians": 7, "route_length_m": 30.0})
    assert (
        main(
            [
                "sim",
                "info",
                "--town",
                "Ring",
                "--scenario",
                f,
                "--seeds",
                "20",
                "--json",
                "--exposure",
                "0",
            ]
        )
        == 0
    )
    rec = json.loads(capsys.readouterr().out)
    assert rec["pedestrians"] == 7 and rec["route_length_m"] == 30.0
    assert rec["cyclists"] == 1  # the Ring's Task 1 value, not overridden
    assert 24.0 <= rec["mean_route_length_m"] <= 36.0
    # the override rescues the small town: 12 m * 1.1 fits in 20 m
    f = _write(tmp_path / "short.yaml", {"route_length_m": 12.0, "route_spread": 0.1})
    assert (
        main(
            [
                "sim",
                "info",
                "--town",
                "Stub",
                "--scenario",
                f,
                "--seeds",
                "10",
                "--json",
                "--exposure",
                "0",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["longest_route_m"] == 20.0

    bad = _write(tmp_path / "bad.yaml", {"pedestrians": 3, "pedestrianz": 3})
    for argv in (
        ["sim", "info", "--town", "Ring", "--scenario", bad],
        ["sim", "render", "--town", "Ring", "--scenario", bad, "--out", str(tmp_path / "x.png")],
        ["eval", "--policy", "dwa", "--town", "Ring", "--task", "1", "--scenario", bad],
        ["train", _write(tmp_path / "t.yaml", _TINY_TRAIN), "--scenario", bad],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "unknown key(s) pedestrianz" in err and "Traceback" not in err
    wrong_type = _write(tmp_path / "type.yaml", {"pedestrians": "many"})
    with pytest.raises(ConfigError, match="scenario.pedestrians"):
        from drlth.envs.registration import env_scenario
        from drlth.sim.towns import read_scenario_file

        env_scenario("DRLTH/Ring-Task1-v0", read_scenario_file(wrong_type))


def test_unknown_town_is_a_clear_error(towns, capsys):
    assert main(["sim", "info", "--town", "Nowhere"]) == 2
    err = capsys.readouterr().err
    assert "no town 'Nowhere'" in err and "Ring" in err and "Traceback" not in err


# ------------------------------------------------------------ every command

_TINY_TRAIN = {
    "seed": 0,
    "total_timesteps": 64,
    "num_envs": 2,
    "model": {"name": "drlth", "feature_dim": 32, "fusion_hidden": 32, "latent_dim": 16},
    "ppo": {"n_steps": 32, "n_epochs": 1, "chunk_len": 32, "minibatch_size": 64},
    "checkpoint_every": 1,
    "log": {"tensorboard": False, "progress_bar": False},
}


def test_every_command_runs_on_an_imported_town(towns, tmp_path, capsys):
    import gymnasium

    import drlth.envs as envs

    # sim info / render
    assert (
        main(
            [
                "sim",
                "info",
                "--town",
                "Ring",
                "--task",
                "2",
                "--seeds",
                "5",
                "--json",
                "--exposure",
                "1",
            ]
        )
        == 0
    )
    rec = json.loads(capsys.readouterr().out)
    assert rec["pedestrians"] == 29 and rec["table_i_route_length_m"] is None
    assert rec["longest_route_m"] is None  # unbounded
    assert rec["crowd"] == "sidewalk" and rec["exposure"]["episodes"] == 1
    assert rec["exposure"]["entries_per_100m"] >= 0.0
    gif = tmp_path / "ring.gif"
    argv = ["sim", "render", "--town", "Ring", "--task", "2", "--steps", "6", "--out", str(gif)]
    assert main(argv) == 0 and gif.stat().st_size > 0

    # Python: make, make_vec and (after register_town) gymnasium.make
    env = envs.make("DRLTH/Ring-Task1-v0")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs) and env.world.scenario.pedestrians == 3
    assert envs.register_town("Ring") == ("DRLTH/Ring-Task1-v0", "DRLTH/Ring-Task2-v0")
    assert gymnasium.make("DRLTH/Ring-Task2-v0").unwrapped.world.scenario.vehicles == 7

    # eval with a scenario file: an empty 15 m route
    empty = {k: 0 for k in COUNTS} | {"route_length_m": 15.0, "route_spread": 0.0}
    f = _write(tmp_path / "empty.yaml", empty)
    out = tmp_path / "eval"
    argv = ["eval", "--policy", "dwa", "--town", "Ring", "--task", "1", "--episodes", "1"]
    argv += ["--workers", "1", "--no-progress", "--scenario", f, "--out", str(out)]
    assert main(argv) == 0
    assert "Ring" in capsys.readouterr().out
    (row,) = list(csv.DictReader(open(out / "episodes.csv")))
    assert row["town"] == "Ring" and row["outcome"] == "success"
    assert float(row["path_length_m"]) < 20.0  # the default Task 1 route is 79 m

    # one PPO update on the Ring, with the scenario file in the saved config
    cfg = _write(tmp_path / "tiny.yaml", _TINY_TRAIN)
    run = tmp_path / "run"
    argv = ["train", cfg, "--town", "Ring", "--scenario", f, "--out", str(run)]
    argv += ["--max-updates", "1"]
    assert main(argv) == 0
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["curriculum"]["stages"] == ["DRLTH/Ring-Task1-v0", "DRLTH/Ring-Task2-v0"]
    assert saved["env_kwargs"]["scenario"] == empty
    (prog,) = list(csv.DictReader(open(run / "progress.csv")))
    assert prog["env_id"] == "DRLTH/Ring-Task1-v0" and int(prog["global_step"]) == 64
