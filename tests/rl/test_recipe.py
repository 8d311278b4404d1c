"""The one-command recipe (``drlth train CONFIG`` with a ``recipe:`` section).

The end-to-end tests run ``configs/recipe_tiny.yaml`` (every phase, a tiny network, Town02 with
short routes) through ``drlth.cli.main.main``; the uninterrupted run is shared by the module.
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from safetensors.torch import load_file

import drlth.rl.recipe as recipe_mod
import drlth.rl.trainer as trainer_mod
from drlth.cli.main import main
from drlth.config import load_dataclass, read_yaml
from drlth.errors import ConfigError
from drlth.rl.config import TrainConfig
from drlth.rl.recipe_config import PHASES

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "configs" / "recipe_tiny.yaml"


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class _Recorder:
    """Wraps a function; counts calls (by phase name for the phase functions) and keeps the
    validation seeds it was given."""

    def __init__(self, fn, seeds: list | None = None):
        self.fn, self.calls, self.seeds = fn, [], seeds

    def __call__(self, *args, **kwargs):
        if self.seeds is not None:  # validate(make_env, model, seeds, ...)
            self.seeds.extend(int(s) for s in args[2])
        else:
            self.calls.append(args[1] if len(args) > 1 else None)
        return self.fn(*args, **kwargs)


def _patch_phases(mp) -> dict[str, _Recorder]:
    recs = {}
    for fn in set(recipe_mod.PHASE_FUNCTIONS.values()):
        recs[fn] = _Recorder(getattr(recipe_mod, fn))
        mp.setattr(recipe_mod, fn, recs[fn])
    return recs


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    """The tiny recipe, uninterrupted: (run dir, stderr, validation seeds, phase calls, s)."""
    out = tmp_path_factory.mktemp("recipe") / "run"
    seeds: list[int] = []
    with pytest.MonkeyPatch.context() as mp:
        torch.set_num_threads(1)
        recs = _patch_phases(mp)
        mp.setattr(recipe_mod, "validate", _Recorder(recipe_mod.validate, seeds))
        mp.setattr(trainer_mod, "validate", _Recorder(trainer_mod.validate, seeds))
        fits = []

        def fit_bc(*args, **kwargs):
            fits.append(kwargs.get("mirror"))
            return real_fit_bc(*args, **kwargs)

        real_fit_bc = recipe_mod.fit_bc
        mp.setattr(recipe_mod, "fit_bc", fit_bc)
        import contextlib
        import io

        err = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stderr(err):
            rc = main(["train", str(TINY), "--out", str(out)])
        seconds = time.perf_counter() - t0
    assert rc == 0, err.getvalue()[-3000:]
    calls = {k: list(v.calls) for k, v in recs.items()}
    calls["fit_bc_mirror"] = fits
    return out, err.getvalue(), seeds, calls, seconds


def test_tiny_recipe_runs_every_phase_and_selects_by_validation(full_run):
    run, err, _, calls, seconds = full_run
    assert seconds < 60.0, seconds
    man = json.loads((run / "recipe.json").read_text())
    assert man["phases"] == list(PHASES) and man["completed"] == list(PHASES)
    assert calls["phase_ppo"] == ["ppo_stage1", "ppo_stage2"]
    # each imitation fit gets its own phase's mirror probability (recipe_tiny.yaml)
    assert calls["fit_bc_mirror"] == [0.25, 0.75]
    for p in PHASES:
        assert f"{p}" in err  # each phase names its progress bar
    # each phase's outputs
    assert (run / "demos" / "demos.npz").is_file()
    with np.load(run / "demos" / "demos.npz", allow_pickle=False) as z:
        assert z["actions"].shape == (64, 2, 2)  # steps x envs x (v, w)
    for d in ("bc/model", "dagger/round_1/model", "ppo_stage1/model", "ppo_stage2/model"):
        assert (run / d / "model.safetensors").is_file(), d
    # stage 1 ended at its promotion (promote_sr 0 after 64 steps); stage 2 started in stage 2
    s1, s2 = man["records"]["ppo_stage1"]["summary"], man["records"]["ppo_stage2"]["summary"]
    assert s1["promoted"] and s1["updates"] == 1
    assert s2["updates"] == 2 and s2["global_step"] == 128
    rows2 = _rows(run / "ppo_stage2" / "progress.csv")
    assert {r["phase"] for r in rows2} == {"ppo_stage2"}
    assert {r["env_id"] for r in rows2} == {"DRLTH/Town02-Stage2-v0"}
    assert float(rows2[-1]["imitation_coef"]) > 0  # the stage's override
    cfg2 = read_yaml(run / "ppo_stage2" / "config.yaml")
    assert cfg2["init_weights"].endswith("ppo_stage1/model") and cfg2["recipe"] is None
    # recipe.csv names the phase of every event
    events = _rows(run / "recipe.csv")
    assert {r["phase"] for r in events} == set(PHASES)
    bc_events = {r["event"] for r in events if r["phase"] == "bc"}
    assert bc_events == {"epoch", "validation", "phase_end"}
    # selection: best = highest validation SR, ties the later; final = the last model
    summary = json.loads((run / "recipe_summary.json").read_text())
    vals = summary["validations"]
    assert [v["phase"] for v in vals] == ["bc", "dagger", "ppo_stage1", "ppo_stage2"]
    top = max(v["sr"] for v in vals)
    best = summary["best"]
    assert best["sr"] == top
    assert (best["phase"], best["update"]) == next(
        (v["phase"], v["update"]) for v in reversed(vals) if v["sr"] == top
    )
    assert summary["final"]["phase"] == "ppo_stage2" and summary["final"]["update"] == 2
    for d in ("best", "final"):
        assert (run / d / "model.safetensors").is_file() and (run / d / "config.json").is_file()
    final = load_file(str(run / "final" / "model.safetensors"))
    last = load_file(str(run / "ppo_stage2" / "model" / "model.safetensors"))
    assert all(torch.equal(final[k], last[k]) for k in last)
    assert [p["name"] for p in summary["phases"]] == list(PHASES)


def test_validation_uses_only_validation_seeds(full_run):
    run, _, seeds, _, _ = full_run
    # selection (2 episodes after BC, DAgger, stage 2) and the curriculum (stage 1) validated
    assert len(seeds) >= 2 * 4
    assert all(990_000 <= s < 1_000_000 for s in seeds), sorted(set(seeds))
    summary = json.loads((run / "recipe_summary.json").read_text())
    assert summary["selection"]["seeds"] == [990_000, 990_001]


def test_killed_recipe_resumes_skipping_completed_phases(full_run, tmp_path, monkeypatch):
    full, *_ = full_run
    out = tmp_path / "run"
    torch.set_num_threads(1)
    real_update = trainer_mod.Trainer.train_update

    def crash_in_stage2(self):
        if self.cfg.curriculum.start_stage == 1 and self.updates == 1:
            raise RuntimeError("killed")  # after stage 2's first update and checkpoint
        return real_update(self)

    with monkeypatch.context() as mp:
        mp.setattr(trainer_mod.Trainer, "train_update", crash_in_stage2)
        with pytest.raises(RuntimeError, match="killed"):
            main(["train", str(TINY), "--out", str(out)])
    man = json.loads((out / "recipe.json").read_text())
    assert man["completed"] == list(PHASES[:-1]) and man["current"] == "ppo_stage2"
    assert not (out / "recipe_summary.json").exists()

    recs = _patch_phases(monkeypatch)
    with pytest.warns(UserWarning, match="get_state"):  # PPO resumed from its checkpoint
        assert main(["train", str(TINY), "--resume", str(out)]) == 0
    assert recs["phase_demos"].calls == [] and recs["phase_bc"].calls == []
    assert recs["phase_dagger"].calls == [] and recs["phase_ppo"].calls == ["ppo_stage2"]
    man = json.loads((out / "recipe.json").read_text())
    assert man["completed"] == list(PHASES) and man["sessions"] == 2
    # the PPO phase resumed from its checkpoint after update 1 (the learner exactly; the DRL-TH
    # env has no get_state, so its episodes restart, drlth.rl.trainer): one row per update
    rows = _rows(out / "ppo_stage2" / "progress.csv")
    ref = _rows(full / "ppo_stage2" / "progress.csv")
    assert [r["update"] for r in rows] == ["1", "2"]
    assert {k: v for k, v in rows[0].items() if k != "steps_per_s"} == {
        k: v for k, v in ref[0].items() if k != "steps_per_s"
    }
    # the phases before the kill are the uninterrupted run's, bit for bit
    for d in ("bc/model", "dagger/round_1/model", "ppo_stage1/model"):
        got = load_file(str(out / d / "model.safetensors"))
        want = load_file(str(full / d / "model.safetensors"))
        assert all(torch.equal(got[k], want[k]) for k in want), d
    summary = json.loads((out / "recipe_summary.json").read_text())
    assert summary["sessions"] == 2 and [p["name"] for p in summary["phases"]] == list(PHASES)
    assert (out / "best" / "model.safetensors").is_file()
    assert (out / "final" / "model.safetensors").is_file()


def _tiny(**recipe) -> dict:
    data = yaml.safe_load(TINY.read_text())
    data["recipe"] = {**data["recipe"], **recipe}
    return data


@pytest.mark.parametrize(
    ("recipe", "key"),
    [
        ({"dagger": {"roundz": 2}}, "recipe.dagger.roundz"),
        ({"bc": {"epochs": 0}}, "recipe.bc.epochs"),
        ({"demos": {"steps": 48}}, "recipe.demos.steps"),
        ({"ppo_stage2": {"overrides": {"ppo": {"imitation_coeff": 0.1}}}}, "imitation_coeff"),
        ({"ppo_stage1": {"overrides": {"model": {"name": "drl-t"}}}}, "overrides.model"),
        ({"ppo_stage2": {"overrides": {"curriculum": {"start_stage": 0}}}}, "start_stage"),
        ({"ppo_stage1": {"timesteps": 0}}, "recipe.ppo_stage1.timesteps"),
        ({"selection": {"seed_offset": 9_999}}, "recipe.selection"),
        ({"bc": {"enabled": False}}, "recipe.dagger needs recipe.bc"),
        ({"max_minutes": -5.0}, "recipe.max_minutes"),
    ],
)
def test_bad_recipe_is_a_config_error_naming_the_key(recipe, key, tmp_path, capsys):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_dataclass(TrainConfig, _tiny(**recipe))
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_tiny(**recipe)))
    assert main(["train", str(path), "--out", str(tmp_path / "run")]) == 2
    assert key in capsys.readouterr().err
    assert not (tmp_path / "run").exists()  # refused before a run directory is made


def test_old_configs_have_no_recipe_and_resume_types_must_match(tmp_path, capsys):
    for name in ("drlth_town02_90min.yaml", "drlth_town02_paper.yaml", "quick.yaml"):
        assert load_dataclass(TrainConfig, read_yaml(ROOT / "configs" / name)).recipe is None
    one = load_dataclass(TrainConfig, read_yaml(ROOT / "configs" / "drlth_town02.yaml"))
    assert one.recipe is not None and one.recipe.max_minutes == 90.0
    (tmp_path / "plain").mkdir()
    assert main(["train", str(TINY), "--resume", str(tmp_path / "plain")]) == 2
    assert "PPO-only run" in capsys.readouterr().err


def test_phase_env_splits_the_envs_over_its_env_ids(tmp_path):
    from drlth.rl.mixed import MixedVecEnv
    from drlth.rl.recipe import Recipe

    data = _tiny()
    data["log"] = {"tensorboard": False, "progress_bar": False}
    calls = []

    def env_factory(env_id, n, seed, **kw):
        calls.append((env_id, n, seed))
        return trainer_mod.default_env_factory(env_id, n, seed, **kw)

    rc = Recipe.create(load_dataclass(TrainConfig, data), tmp_path / "run", env_factory=env_factory)
    try:
        env = rc.make_phase_env(("DRLTH/Town02-Stage1-v0", "DRLTH/Town02-Stage2-v0"), 5, 7)
        assert isinstance(env, MixedVecEnv) and env.num_envs == 5
        assert calls == [("DRLTH/Town02-Stage1-v0", 3, 7), ("DRLTH/Town02-Stage2-v0", 2, 10)]
        obs, _ = env.reset(seed=7)
        assert obs["fpv"].shape[0] == 5 and [p.num_envs for p in env.parts] == [3, 2]
        env.close()
        calls.clear()
        rc.make_phase_env(None, 2, 3).close()  # null: the first curriculum stage
        assert calls == [("DRLTH/Town02-Stage1-v0", 2, 3)]
        with pytest.raises(ConfigError, match="fewer than"):
            rc.make_phase_env(("a", "b", "c"), 2, 0)
    finally:
        rc.close()


def test_time_shares_make_cumulative_deadlines(tmp_path):
    from drlth.rl.recipe import Recipe

    data = _tiny(max_minutes=10.0)
    for p, share in zip(PHASES, (1.0, 1.0, 2.0, 2.0, 4.0)):
        data["recipe"][p] = {**data["recipe"].get(p, {}), "time_share": share}
    data["log"] = {"tensorboard": False, "progress_bar": False}
    rc = Recipe.create(load_dataclass(TrainConfig, data), tmp_path / "run")
    try:
        ends = [rc.deadline(p) - rc.clock0 for p in PHASES]
        np.testing.assert_allclose(ends, [60.0, 120.0, 240.0, 360.0, 600.0])
    finally:
        rc.close()
    # --max-minutes replaces recipe.max_minutes; resuming keeps the clock of finished phases
    man = json.loads((tmp_path / "run" / "recipe.json").read_text())
    man["clock_s"] = 100.0
    (tmp_path / "run" / "recipe.json").write_text(json.dumps(man))
    rc = Recipe.resume(tmp_path / "run", max_minutes=20.0)
    try:
        assert rc.now() >= 100.0
        assert rc.deadline("ppo_stage2") - rc.clock0 == pytest.approx(1200.0)
    finally:
        rc.close()


@pytest.mark.parametrize("hand_on,want", [("best", "dagger/round_1/model"), ("last", None)])
def test_dagger_hands_on_its_best_validated_round(hand_on, want, tmp_path, monkeypatch):
    dagger = {"rounds": 2, "steps": [32], "epochs": 1, "hand_on": hand_on}
    data = _tiny(
        demos={"steps": 32},
        dagger=dagger,
        ppo_stage1={"enabled": False},
        ppo_stage2={"enabled": False},
    )
    data["log"] = {"tensorboard": False, "progress_bar": False}
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(data))
    sr = iter([0.5, 1.0, 0.0])  # BC, round 1, round 2
    monkeypatch.setattr(
        recipe_mod.Recipe, "validate_model", lambda self, m: {"DRLTH/Town02-Stage1-v0": next(sr)}
    )
    assert main(["train", str(path), "--out", str(tmp_path / "run")]) == 0
    man = json.loads((tmp_path / "run" / "recipe.json").read_text())
    assert [v["sr"] for v in man["validations"]] == [0.5, 1.0, 0.0]
    assert man["records"]["dagger"]["model"] == (want or "dagger/round_2/model")
    assert man["best"]["round"] == 1
