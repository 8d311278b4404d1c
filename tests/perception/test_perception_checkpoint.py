"""Perception checkpoints: safetensors + JSON round trip, malformed ones refused clearly."""

from __future__ import annotations

import json

import pytest
import torch
from perception_helpers import calibrate_bn

from drlth.checkpoint import load_checkpoint
from drlth.errors import CheckpointError
from drlth.perception.bevnet import BevNet, BevNetConfig
from drlth.perception.checkpoint import load_network, save_network
from drlth.perception.erfnet import ERFNet, ERFNetConfig


def test_round_trip_erfnet_and_bevnet(tmp_path):
    erf = calibrate_bn(
        ERFNet(ERFNetConfig(num_classes=3, dropout_128=0.2)), torch.rand(2, 3, 84, 84)
    )
    cfg = BevNetConfig(point_features=5, mlp_widths=(16, 24), unet_widths=(8, 16))
    pts = torch.randn(1, 200, 5) * 6
    bev = calibrate_bn(BevNet(cfg), pts)
    d_erf = save_network(erf, tmp_path / "erf", state={"epoch": 3})
    d_bev = save_network(bev, tmp_path / "bev", name="step_10")
    state = load_checkpoint(d_erf).state
    assert state["algo"] == "perception" and state["network"] == "erfnet"
    assert state["epoch"] == 3 and state["config"]["num_classes"] == 3
    erf2 = load_network(d_erf)
    bev2 = load_network(tmp_path / "bev")  # a run directory: its latest checkpoint
    assert erf2.cfg == erf.cfg and bev2.cfg == cfg and not bev2.training
    image = torch.rand(1, 3, 84, 84)
    with torch.no_grad():
        torch.testing.assert_close(erf2(image), erf(image), atol=0, rtol=0)
        torch.testing.assert_close(bev2(pts), bev(pts), atol=0, rtol=0)
    assert d_bev.name == "step_10"
    assert not list(tmp_path.rglob("*.pt")) and not list(tmp_path.rglob("*.pkl"))


def test_malformed_checkpoints_are_clear_errors(tmp_path):
    d = save_network(BevNet(BevNetConfig(mlp_widths=(8,), unet_widths=(8, 8))), tmp_path / "r")
    sj = d / "state.json"
    good = json.loads(sj.read_text())

    def with_state(**changes):
        sj.write_text(json.dumps({**good, **changes}))

    with_state(config={**good["config"], "bogus": 1})
    with pytest.raises(CheckpointError, match="bogus"):
        load_network(d)
    with_state(network="cadnet")
    with pytest.raises(CheckpointError, match="unknown perception network 'cadnet'"):
        load_network(d)
    with_state(algo="ppo")
    with pytest.raises(CheckpointError, match="not a perception checkpoint"):
        load_network(d)
    with_state(config={**good["config"], "mlp_widths": [16]})
    with pytest.raises(CheckpointError, match="weights do not match bevnet"):
        load_network(d)
    sj.write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_network(d)
    with_state()
    load_network(d)  # intact again
    blob = bytearray((d / "model.safetensors").read_bytes())
    blob[-1] ^= 0xFF
    (d / "model.safetensors").write_bytes(bytes(blob))
    with pytest.raises(CheckpointError, match="digest"):
        load_network(d)
    with pytest.raises(CheckpointError):
        load_network(tmp_path / "nowhere")
