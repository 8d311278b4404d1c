"""``drlth bench deploy --json``: the Navigator tick latency (a short run)."""

import json
import subprocess
import sys

from deploy_helpers import ROOT

from drlth.cli.main import main


def test_bench_deploy_json(onnx_path, capsys):
    argv = ["bench", "deploy", "--json", "--onnx", str(onnx_path), "--iters", "30", "--warmup", "5"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["backend"] == "onnxruntime" and out["batch"] == 1 and out["iters"] == 30
    assert 0 < out["latency_ms_p50"] <= out["latency_ms_p99"]
    assert out["meets_target"] == (out["latency_ms_p99"] <= out["target_ms"] == 5.0)
    assert out["providers"] == ["CPUExecutionProvider"] and out["safety"] is True
    assert sum(out["states"].values()) == 30 and "error" not in out["states"]
    assert main(["bench", "deploy", "--onnx", str(onnx_path), "--iters", "0"]) == 2


def test_deploy_core_is_torch_free():
    code = (
        "import sys\n"
        "import drlth.deploy.navigator, drlth.deploy.safety, drlth.deploy.watchdog\n"
        "import drlth.deploy.bag, drlth.deploy.convert, drlth.deploy.runtime\n"
        "import drlth.deploy.simlink, drlth.deploy.suite, drlth.deploy.ros2\n"
        "import drlth.deploy.foxglove\n"
        "print('torch' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )  # fmt: skip
    assert out.stdout.strip() == "False"
