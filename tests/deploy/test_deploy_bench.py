"""``drlth bench deploy --json``: the Navigator tick latency (a short run)."""

import json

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


def test_bench_deploy_with_learned_perception(onnx_path, capsys):
    argv = ["bench", "deploy", "--json", "--onnx", str(onnx_path), "--perception", "learned",
            "--points", "2000", "--iters", "12", "--warmup", "2"]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["perception"] == "learned" and out["points"] == 2000
    assert out["target_ms"] == 35.0 and out["meets_target"] == (out["latency_ms_p99"] <= 35.0)
    assert 0 < out["latency_cpu_ms_p50"] <= out["latency_cpu_ms_p99"]
    assert sum(out["states"].values()) == 12 and "error" not in out["states"]
    assert main(["bench", "deploy", "--perception", "learned", "--points", "0"]) == 2
