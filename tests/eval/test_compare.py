"""Paired comparison of eval runs (drlth compare) and the exact McNemar test."""

from __future__ import annotations

import json

import pytest
from scipy.stats import binomtest

from drlth.cli.main import main
from drlth.eval.records import write_episodes_csv
from drlth.eval.stats import mcnemar_exact


@pytest.mark.parametrize("b,c", [(0, 0), (1, 0), (0, 7), (3, 12), (25, 25), (40, 400)])
def test_mcnemar_equals_scipys_two_sided_binomial_test(b, c):
    want = 1.0 if b + c == 0 else binomtest(b, b + c, 0.5).pvalue
    assert mcnemar_exact(b, c) == pytest.approx(want, rel=1e-9)
    assert mcnemar_exact(b, c) == mcnemar_exact(c, b)


def _rows(method, outcomes, task=2, seed0=1_000_000):
    return [
        {
            "method": method, "town": "Town02", "task": task, "density": None, "weather": "",
            "seed": seed0 + i, "outcome": o, "collision": "", "steps": 10, "time_s": 1.0,
        }
        for i, o in enumerate(outcomes)
    ]  # fmt: skip


def test_compare_pairs_by_seed_and_counts_discordant_pairs(tmp_path, capsys):
    a = ["success"] * 8 + ["collision"] * 2  # seeds 0..9
    b = ["success"] * 3 + ["timeout"] * 5 + ["success"] * 2
    rows_a = _rows("warm", a) + _rows("warm", ["success"], task=1)
    rows_b = list(reversed(_rows("rl", b)))  # order must not matter, only the seed
    rows_b += _rows("rl", ["success"], seed0=2_000_000)  # unpaired seed
    for name, rows in (("a", rows_a), ("b", rows_b)):
        (tmp_path / name).mkdir()
        write_episodes_csv(tmp_path / name / "episodes.csv", rows)
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--json"]) == 0
    (rec,) = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert rec["task"] == 2 and rec["pairs"] == 10  # Task 1 is in A only: no record
    assert (rec["a_only"], rec["b_only"]) == (5, 2)
    assert (rec["sr_a"], rec["sr_b"]) == (0.8, 0.5)
    assert rec["unpaired_b"] == 1 and rec["unpaired_a"] == 0
    assert rec["p_mcnemar"] == pytest.approx(binomtest(2, 7, 0.5).pvalue)
    assert (rec["method_a"], rec["method_b"]) == ("warm", "rl")


def test_compare_without_a_shared_cell_is_a_clear_error(tmp_path, capsys):
    for name, task in (("a", 1), ("b", 2)):
        (tmp_path / name).mkdir()
        write_episodes_csv(tmp_path / name / "episodes.csv", _rows(name, ["success"], task))
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b")]) == 2
    assert "share no cell" in capsys.readouterr().err
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "missing")]) == 2
    assert "not found" in capsys.readouterr().err
