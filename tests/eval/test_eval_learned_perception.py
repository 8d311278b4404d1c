"""``drlth eval --perception learned``: the policy drives on the networks' masks (ERFNet given
as a perception checkpoint, exported on the fly; the BEV network as ONNX), and bad arguments
fail before any episode."""

import json

import numpy as np
import pytest
import torch

from drlth.cli.main import main
from drlth.perception.bevnet import BevNet, BevNetConfig
from drlth.perception.checkpoint import save_network
from drlth.perception.erfnet import ERFNet
from drlth.perception.export import export_bevnet

CKPT = "checkpoints/drlth-town02"


@pytest.fixture(scope="module")
def nets(tmp_path_factory):
    d = tmp_path_factory.mktemp("nets")
    torch.manual_seed(1)
    erf_dir = save_network(ERFNet().eval(), d / "erfnet")
    (d / "bevnet.onnx").write_bytes(
        export_bevnet(BevNet(BevNetConfig(unet_widths=(8, 16, 32))).eval())
    )
    return str(erf_dir), str(d / "bevnet.onnx")


def _eval(tmp_path, name, *extra):
    out = tmp_path / name
    args = ["eval", "--checkpoint", CKPT, "--town", "Town02", "--task", "1", "--episodes", "1"]
    args += ["--workers", "1", "--no-progress", "--json", "--out", str(out), *extra]
    assert main(args) == 0
    return np.genfromtxt(next((out / "trajectories").iterdir()), delimiter=",", names=True)


def test_eval_drives_on_the_learned_masks(nets, tmp_path, capsys):
    erf, bev = nets
    geo = _eval(tmp_path, "geo")
    flags = ["--perception", "learned", "--erfnet", erf, "--bevnet", bev]
    learned = _eval(tmp_path, "learned", *flags)
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines() if x.startswith("{")]
    assert len(lines) == 2 and all(r["episodes"] == 1 for r in lines)
    # the same seed and scene, other masks: untrained networks send the policy elsewhere
    assert (geo["x"][0], geo["y"][0]) == (learned["x"][0], learned["y"][0])
    n = min(len(geo), len(learned))
    assert not np.allclose(geo["w"][:n], learned["w"][:n])


def test_eval_learned_perception_bad_arguments(nets, tmp_path, capsys):
    erf, bev = nets
    base = ["eval", "--checkpoint", CKPT, "--town", "Town02", "--task", "1", "--episodes", "1"]
    cases = [
        (["--erfnet", erf], "need --perception learned"),
        (["--perception", "learned"], "needs --erfnet and/or --bevnet"),
        (["--perception", "learned", "--erfnet", str(tmp_path / "none")], "not found"),
        (["--perception", "learned", "--erfnet", bev], "not an exported ERFNet"),
    ]
    for extra, msg in cases:
        assert main(base + extra) != 0
        assert msg in capsys.readouterr().err
