"""``drlth perception train-teacher | train-student | train-bev | eval | export`` end to end on
tiny synthetic folders, and their one-line errors."""

from __future__ import annotations

import json

import pytest
import yaml
from synthetic import write_cityscapes, write_kitti

import drlth.perception.train as perception_train
from drlth.checkpoint import load_checkpoint
from drlth.cli.main import main

QUIET = {"progress": False, "tensorboard": False}


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli-data")
    write_cityscapes(root / "cs", 4)
    write_cityscapes(root / "cs", 2, split="val", seed=1)
    write_kitti(root / "kitti", 3)
    return root


def _yaml(path, doc):
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def test_image_commands_end_to_end(data, tmp_path, capsys):
    teacher_cfg = _yaml(
        tmp_path / "teacher.yaml",
        {
            "data": {"root": str(data / "cs")},
            "image_size": [40, 40],
            "network": {
                "hidden_sizes": [8, 16, 16, 16],
                "depths": [1, 1, 1, 1],
                "num_attention_heads": [1, 1, 1, 1],
                "decoder_hidden_size": 16,
            },
            "optim": {"epochs": 1, "batch_size": 4},
            "log": QUIET,
        },
    )
    assert main(["perception", "train-teacher", teacher_cfg, "--out", str(tmp_path / "t")]) == 0
    student_cfg = _yaml(
        tmp_path / "student.yaml",
        {
            "data": {"root": str(data / "cs")},
            "network": {"image_height": 32, "image_width": 32},
            "teacher": str(tmp_path / "t"),
            "label_fraction": 0.25,
            "optim": {"epochs": 2, "batch_size": 4},
            "log": QUIET,
        },
    )
    argv = ["perception", "train-student", student_cfg, "--out", str(tmp_path / "s")]
    assert main([*argv, "--set", "optim.epochs=1"]) == 0
    st = load_checkpoint(tmp_path / "s" / "checkpoints" / "epoch-0001").state
    assert st["train_config"]["optim"]["epochs"] == 1 and st["labelled_frames"] == 1
    capsys.readouterr()
    out_json = tmp_path / "m" / "eval.json"
    ev = ["perception", "eval", "--checkpoint", str(tmp_path / "s"), "--data", str(data / "cs")]
    assert main([*ev, "--json", "--out", str(out_json)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["network"] == "erfnet" and r["frames"] == 2 and 0 <= r["miou"] <= 1
    assert json.loads(out_json.read_text()) == r
    assert main([*ev, "--split", "train"]) == 0
    table = capsys.readouterr().out
    assert "weather=sunny" in table and "weather=fog" in table and "town=Town02" in table
    onnx_path = tmp_path / "erfnet.onnx"
    assert (
        main(["perception", "export", "--checkpoint", str(tmp_path / "s"), "--out", str(onnx_path)])
        == 0
    )
    assert "|ORT - torch|" in capsys.readouterr().out and onnx_path.stat().st_size > 1e6
    # the teacher is evaluated through its merged classes, at its own size
    assert (
        main(
            [
                "perception",
                "eval",
                "--checkpoint",
                str(tmp_path / "t"),
                "--data",
                str(data / "cs"),
                "--json",
            ]
        )
        == 0
    )
    r = json.loads(capsys.readouterr().out)
    assert r["network"] == "segformer" and r["image_size"] == [40, 40]
    assert (
        main(
            [
                "perception",
                "export",
                "--checkpoint",
                str(tmp_path / "t"),
                "--out",
                str(tmp_path / "t.onnx"),
            ]
        )
        == 2
    )
    assert "segformer is not exported" in capsys.readouterr().err


def test_bev_commands_end_to_end(data, tmp_path, capsys):
    cfg = _yaml(
        tmp_path / "bev.yaml",
        {
            "data": {"root": str(data / "kitti")},
            "network": {"mlp_widths": [8, 16], "unet_widths": [8, 16]},
            "optim": {"epochs": 2, "batch_size": 2},
            "log": QUIET,
        },
    )
    run = tmp_path / "bev"
    assert main(["perception", "train-bev", cfg, "--out", str(run), "--threads", "1"]) == 0
    assert main(["perception", "train-bev", cfg, "--out", str(run)]) == 2
    assert "already holds a run; use --resume" in capsys.readouterr().err
    assert main(["perception", "train-bev", "--resume", str(run)]) == 0  # nothing left to do
    assert main(["perception", "train-bev", cfg, "--resume", str(run)]) == 2
    capsys.readouterr()
    ev = ["perception", "eval", "--checkpoint", str(run), "--data", str(data / "kitti"), "--json"]
    assert main([*ev, "--target", "maps"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["target"] == "maps" and r["pixels"] == 3 * 64 * 64
    onnx_path = tmp_path / "bev.onnx"
    assert main(["perception", "export", "--checkpoint", str(run), "--out", str(onnx_path)]) == 0
    err = float(capsys.readouterr().out.split("=")[-1])
    assert err < 1e-3


def test_strict_config_and_clear_errors(data, tmp_path, capsys, monkeypatch):
    cfg = _yaml(tmp_path / "bev.yaml", {"data": {"root": str(data / "kitti")}, "bogus": 1})
    assert main(["perception", "train-bev", cfg, "--out", str(tmp_path / "r")]) == 2
    assert "unknown config key(s) bogus" in capsys.readouterr().err
    cfg = _yaml(tmp_path / "s.yaml", {"data": {"root": str(tmp_path / "nowhere")}})
    assert main(["perception", "train-student", cfg, "--set", "optim.lr=-1"]) == 2
    assert "optim.lr must be > 0" in capsys.readouterr().err
    assert main(["perception", "train-student", cfg, "--out", str(tmp_path / "r2")]) == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and "Traceback" not in err
    # a bad --out is refused before any data is read
    blocker = tmp_path / "afile"
    blocker.write_text("x")

    def no_scan(*a, **k):
        raise AssertionError("read the data before checking --out")

    monkeypatch.setattr(perception_train, "scan_cityscapes", no_scan)
    assert main(["perception", "train-student", cfg, "--out", str(blocker / "run")]) == 2
    assert "is a file" in capsys.readouterr().err
    ev = ["perception", "eval", "--checkpoint", str(tmp_path), "--data", str(data / "cs")]
    assert main([*ev, "--out", str(tmp_path / "x.txt")]) == 2
    assert "must end in one of .json" in capsys.readouterr().err
    assert main(["perception", "train-teacher"]) == 2
    assert "give a CONFIG" in capsys.readouterr().err
