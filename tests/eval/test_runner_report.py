"""Runner (same seeds -> same records, any worker count), records round trip, reports."""

from pathlib import Path

import numpy as np
import pytest

from drlth.errors import CheckpointError, ConfigError
from drlth.eval.metrics import episode_metrics
from drlth.eval.records import read_episodes_csv, read_trajectory_csv
from drlth.eval.report import build_report, summary_markdown, summary_rows
from drlth.eval.runner import (
    EVAL_SEED_BASE,
    EnvSpec,
    PolicySpec,
    build_policy,
    eval_seeds,
    evaluate,
    write_outputs,
)
from drlth.eval.tables import table2, table3, table4

DATA = Path(__file__).parent / "data"
TOY = EnvSpec("DRLTH/Toy-v0", town="Town02", task=2, kwargs={"n_static": 2, "n_pedestrians": 3})


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "trajectory"} for r in rows]


def test_seeds_disjoint_from_training():
    s = eval_seeds(20, 5)
    assert s[0] == EVAL_SEED_BASE + 5 and len(set(s)) == 20
    with pytest.raises(ConfigError):
        eval_seeds(0)


def test_same_seeds_same_records_across_workers(tmp_path):
    pol = PolicySpec("planner", "dwa")
    r1, s1 = evaluate(pol, TOY, episodes=4, workers=1, progress=False)
    r2, s2 = evaluate(pol, TOY, episodes=4, workers=2, out_dir=tmp_path, progress=False)
    assert _strip(r1) == _strip(r2)
    assert s1 == s2
    r3, _ = evaluate(pol, TOY, episodes=4, seed_offset=4, workers=1, progress=False)
    assert [r["seed"] for r in r3] != [r["seed"] for r in r1]
    assert _strip(r3) != _strip(r1)


def test_records_roundtrip_and_recompute(tmp_path):
    rows, s = evaluate(
        PolicySpec("planner", "orca"), TOY, episodes=3, workers=1, out_dir=tmp_path, progress=False
    )
    write_outputs(tmp_path, rows, [s])
    back = read_episodes_csv(tmp_path / "episodes.csv")
    assert [r["seed"] for r in back] == [r["seed"] for r in rows]
    for r in back:
        tr = read_trajectory_csv(tmp_path / r["trajectory"])
        assert list(tr)[:6] == ["t", "x", "y", "yaw", "v", "w"]
        m = episode_metrics(
            tr["t"],
            tr["x"],
            tr["y"],
            tr["yaw"],
            tr["v"],
            tr["w"],
            r["outcome"],
            r["collision"],
            min_ped_dist=tr["min_ped_dist"],
        )
        assert m.path_length_m == pytest.approx(r["path_length_m"], rel=1e-4)
        assert m.ps == pytest.approx(r["ps"], rel=1e-3, abs=1e-5)
        assert m.steps == r["steps"]
    assert (tmp_path / "summary.json").is_file()


def test_missing_or_empty_checkpoint_is_clear_error(tmp_path):
    with pytest.raises(CheckpointError, match="not found"):
        build_policy(PolicySpec("checkpoint", str(tmp_path / "nope")))
    with pytest.raises(CheckpointError, match="no usable checkpoint"):
        build_policy(PolicySpec("checkpoint", str(tmp_path)))


def _fixed_rows():
    rows = []
    spec = [
        ("DRL-TH", "Town02", 1, None, 19, 20),
        ("dwa", "Town02", 1, None, 12, 20),
        ("dwa", "Town01", 2, None, 5, 20),
        ("DRL-TH", "Town02", None, 0.0, 19, 20),
        ("DRL-TH", "Town02", None, 0.5, 16, 20),
        ("dwa", "Town02", None, 0.5, 3, 20),
    ]
    for m, town, task, dens, k, n in spec:
        for i in range(n):
            ok = i < k
            rows.append(
                dict(
                    method=m,
                    town=town,
                    task=task,
                    density=dens,
                    weather="",
                    seed=i,
                    outcome="success" if ok else ("collision" if i % 2 else "timeout"),
                    collision="" if ok or i % 2 == 0 else "pedestrian",
                    time_s=60.0 + i,
                    alv=1.5 + 0.01 * i,
                    aav=0.1 + 0.005 * i,
                    ps=0.02 + 0.001 * i,
                    ps_per_m=0.01,
                    path_length_m=100.0,
                    min_ped_dist_m=1.0,
                    discomfort_freq=0.0,
                )
            )
    return rows


@pytest.mark.parametrize("name,fn", [("table2", table2), ("table3", table3), ("table4", table4)])
@pytest.mark.parametrize("ext", ["md", "tex", "csv"])
def test_tables_match_stored_files(name, fn, ext):
    t = fn(_fixed_rows())
    text = {"md": t.to_markdown, "tex": t.to_latex, "csv": t.to_csv}[ext]()
    assert text == (DATA / f"{name}.{ext}").read_text()


def test_table2_hand_values():
    t = table2(_fixed_rows())
    first = t.body[0]
    assert first[:2] == ["Town02", "DRL-TH"]
    assert first[2] == "19/20"
    assert first[3] == f"{np.mean(60.0 + np.arange(19)):.2f}"  # AT over successes: 69.00


def test_report_skips_missing_inputs(tmp_path):
    msgs = build_report([tmp_path / "missing"], tmp_path / "rep")
    assert any("no such folder" in m for m in msgs)
    assert any("skipped reward curves" in m for m in msgs)
    assert not (tmp_path / "rep" / "table2.md").exists()


def test_report_from_eval_and_training_log(tmp_path):
    rows, s = evaluate(
        PolicySpec("planner", "route"),
        TOY,
        episodes=2,
        workers=1,
        out_dir=tmp_path / "ev",
        progress=False,
    )
    write_outputs(tmp_path / "ev", rows, [s])
    log = tmp_path / "train" / "drlth"
    log.mkdir(parents=True)
    (log / "log.csv").write_text("global_step,return_mean,stage\n0,-5,1\n100,-2,1\n200,x,2\n")
    msgs = build_report([tmp_path / "ev", tmp_path / "train"], tmp_path / "rep")
    out = tmp_path / "rep"
    assert (out / "table2.md").is_file() and (out / "reward_curves.png").is_file()
    assert (out / "trajectories_Town02_task2.png").is_file()
    assert (out / "summary.md").read_text().count("| route | Town02 | 2 |") == 1
    assert any("skipped table3" in m for m in msgs)


def test_summary_markdown_intervals_and_counts():
    sums = summary_rows(_fixed_rows())
    lines = summary_markdown(sums).splitlines()
    body = [ln for ln in lines if ln.startswith("| ") and not ln.startswith("| Method")]
    assert len(body) == 6
    # method order, Table II cells (Town02 before Town01) before density levels
    assert [ln.split(" | ")[0:4] for ln in body[:3]] == [
        ["| DRL-TH", "Town02", "1", "-"],
        ["| DRL-TH", "Town02", "-", "0.0"],
        ["| DRL-TH", "Town02", "-", "0.5"],
    ]
    first = body[0].split(" | ")
    assert first[5] == "19/20" and first[6] == "[0.76, 0.99]"  # Wilson 19/20 (EVALUATION.md)
    at = float(first[7].split(" ")[0])
    assert at == pytest.approx(69.0, abs=0.05)  # mean of 60..78
    assert first[11] == "1/0/0/0/0" and first[12] == "0 |"  # seed 19 is odd: a collision
    dwa01 = next(ln for ln in body if "| dwa | Town01 | 2 |" in ln).split(" | ")
    assert dwa01[5] == "5/20" and dwa01[11] == "8/0/0/0/0" and dwa01[12] == "7 |"
