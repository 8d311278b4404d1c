"""Output paths are checked before a command's work starts (drlth.paths)."""

from __future__ import annotations

import pytest

import drlth.envs
from drlth.cli.main import main
from drlth.errors import ConfigError
from drlth.paths import output_dir, output_file


@pytest.fixture
def blocker(tmp_path):
    """A plain file where a folder would have to be."""
    f = tmp_path / "afile"
    f.write_text("x")
    return f


def _no_env(*a, **k):
    raise AssertionError("the command started its work before checking --out")


@pytest.mark.parametrize(
    "argv,message",
    [
        (["sim", "render", "--out", "{b}/scene.gif"], "is a file"),
        (["sim", "render", "--out", "{t}/scene.txt"], "must end in one of .gif, .png"),
        (["eval", "--policy", "dwa", "--episodes", "1", "--out", "{b}"], "is a file"),
        (["eval", "--policy", "dwa", "--episodes", "1", "--out", "{b}/sub"], "is a file"),
        (["report", "--runs", "{t}", "--out", "{b}"], "is a file"),
        (["export", "--model", "drlth", "--out", "{t}/m.onnx/"], "is a folder"),
        (["export", "--model", "drlth", "--out", "{t}/model.bin"], "must end in one of .onnx"),
        (["train", "configs/recipe_tiny.yaml", "--out", "{b}"], "is a file"),
        (["train", "configs/recipe_tiny.yaml", "--out", "{b}/run"], "is a file"),
        (["perception", "train-bev", "configs/perception/bev.yaml", "--out", "{b}"], "is a file"),
        (
            ["perception", "train-student", "configs/perception/student.yaml", "--out", "{b}/r"],
            "is a file",
        ),
        (
            ["perception", "eval", "--checkpoint", "{t}", "--data", "{t}", "--out", "{t}/m.csv"],
            "must end in one of .json",
        ),
        (["perception", "export", "--checkpoint", "{t}", "--out", "{t}/m.onnx/"], "is a folder"),
    ],
)
def test_bad_out_is_a_one_line_error_before_any_work(
    argv, message, blocker, tmp_path, capsys, monkeypatch
):
    (tmp_path / "m.onnx").mkdir()
    monkeypatch.setattr(drlth.envs, "make", _no_env)
    monkeypatch.setattr(drlth.envs, "make_vec", _no_env)
    argv = [a.format(b=blocker, t=tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert blocker.read_text() == "x"  # nothing overwritten


def test_output_helpers_create_missing_folders(tmp_path):
    d = output_dir(tmp_path / "a" / "b")
    assert d.is_dir()
    f = output_file(tmp_path / "c" / "d" / "x.gif", (".gif",))
    assert f.parent.is_dir() and not f.exists()
    with pytest.raises(ConfigError, match="is a folder"):
        output_file(tmp_path / "a")
