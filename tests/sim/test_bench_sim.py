"""`drlth bench sim` (the CLI, in a fresh process: the OpenMP wait policy is read at load)."""

import json
import subprocess
import sys


def _bench(*extra):
    cmd = [sys.executable, "-m", "drlth.cli.main", "bench", "sim", "--json", "--num-envs", "3",
           "--steps", "3", "--warmup", "2", "--sweep=", *extra]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def test_bench_sim_reports_the_documented_keys_and_the_wait_policy():
    r = _bench("--omp-wait", "active", "--threads", "1")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("env_steps_per_s", "num_envs", "agents", "scenario", "sensors"):
        assert key in out
    assert out["num_envs"] == 3 and out["env_steps_per_s"] > 0
    assert out["sensors"] == ["lidar_ranges", "bev", "fpv"]
    assert out["omp_wait_policy"] == "active" and out["threads"] == 1


def test_bench_sim_rejects_a_bad_thread_count_clearly():
    r = _bench("--threads", "-1")
    assert r.returncode != 0
    assert "--threads must be in" in r.stderr and "Traceback" not in r.stderr
