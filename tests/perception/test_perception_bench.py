"""``drlth bench perception``: its figures, targets and the raw-sensor hook (a few runs only)."""

from __future__ import annotations

import argparse
import json

from drlth.bench import perception as bench
from drlth.cli.main import main


def _args(**kw):
    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    return p.parse_args([f"--{k.replace('_', '-')}={v}" for k, v in kw.items()])


def test_latencies_targets_and_the_raw_sensor_hook():
    calls = []

    def raw(num_envs, steps):
        calls.append((num_envs, steps))
        return {"env_steps_per_s": 1234.0}

    r = bench.run(_args(iters=3, warmup=1, points=500, policy="", raw_envs=8), raw_sensors=raw)
    assert calls == [(8, 100)] and r["raw_sensors_env_steps_per_s"] == 1234.0
    for k in ("erfnet", "bevnet"):
        assert 0 < r[f"{k}_ms_p50"] <= r[f"{k}_ms_p99"]
    assert "step_ms_p99" not in r and r["policy"] is None
    assert r["meets_targets"].keys() == {"erfnet_ms_p99", "bevnet_ms_p99"}
    assert r["meets_targets"]["erfnet_ms_p99"] == (r["erfnet_ms_p99"] <= 15.0)
    assert r["backend"] == "onnxruntime" and r["image_size"] == [84, 84] and r["threads"] == 1


def test_control_step_with_the_shipped_policy(capsys):
    argv = ["bench", "perception", "--json", "--iters", "3", "--warmup", "1", "--points", "500"]
    assert main(argv) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["step_ms_p99"] >= r["erfnet_ms_p50"] and "drlth-town02" in r["policy"]
    assert r["raw_sensors"].startswith("not measured")
    assert set(r["targets_ms_p99"]) == {"erfnet_ms_p99", "bevnet_ms_p99", "step_ms_p99"}
