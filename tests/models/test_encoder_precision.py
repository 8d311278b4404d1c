"""Channels-last and bfloat16 encoders against a plain float32 NCHW oracle."""

from __future__ import annotations

import pytest
import torch
from torch.nn import functional as F

from drlth.errors import ConfigError
from drlth.models import build_model
from drlth.models.checkpoint import load_model, save_model
from drlth.models.encoders import BEVEncoder, FPVEncoder, mask_to_input, set_encoder_precision


def _plain_nchw(enc: torch.nn.Module, mask: torch.Tensor) -> torch.Tensor:
    """The encoder's maths with contiguous NCHW tensors and F.conv2d, layer by layer."""
    x = mask_to_input(mask).contiguous()
    for layer in enc.conv:
        if isinstance(layer, torch.nn.Conv2d):
            x = F.conv2d(x, layer.weight.contiguous(), layer.bias, layer.stride, layer.padding)
        else:
            x = torch.relu(x)
    return enc.fc(x.contiguous().flatten(1))


@pytest.mark.parametrize("cls,size", [(FPVEncoder, 84), (BEVEncoder, 64)])
def test_channels_last_encoder_equals_plain_nchw_convolutions(cls, size, gen):
    torch.manual_seed(0)
    enc = cls(32)
    for layer in enc.conv:
        if isinstance(layer, torch.nn.Conv2d) and layer.in_channels > 1:
            assert layer.weight.is_contiguous(memory_format=torch.channels_last)
    mask = (torch.rand(5, size, size, generator=gen) > 0.5).to(torch.uint8)
    out = enc(mask)
    ref = _plain_nchw(enc, mask)
    torch.testing.assert_close(out, ref, atol=1e-5, rtol=1e-5)
    g_out = torch.autograd.grad(out.square().sum(), list(enc.parameters()))
    g_ref = torch.autograd.grad(ref.square().sum(), list(enc.parameters()))
    for a, b in zip(g_out, g_ref, strict=True):
        torch.testing.assert_close(a, b, atol=1e-4, rtol=1e-4)


def test_bf16_encoders_are_bf16_and_close_to_fp32(gen):
    torch.manual_seed(0)
    model = build_model({"name": "drlth", "feature_dim": 64, "fusion_hidden": 64})
    obs = {
        "fpv": (torch.rand(8, 6, 84, 84, generator=gen) > 0.4).to(torch.uint8),
        "bev": (torch.rand(8, 6, 64, 64, generator=gen) > 0.4).to(torch.uint8),
        "velocity": torch.rand(8, 2, generator=gen),
        "goal": torch.rand(8, 3, generator=gen),
    }

    def run(precision):
        assert set_encoder_precision(model, precision) == 2
        model.zero_grad()
        fr, fl = model.encode(obs["fpv"].flatten(0, 1), obs["bev"].flatten(0, 1))
        out = model.forward_features(fr.view(8, 6, -1), fl.view(8, 6, -1), obs["velocity"],
                                     obs["goal"])  # fmt: skip
        (out.mean.sum() + out.value.sum()).backward()
        grads = {k: p.grad.clone() for k, p in model.named_parameters() if p.grad is not None}
        return fr.detach(), out, grads

    fr32, out32, g32 = run("fp32")
    fr16, out16, g16 = run("bf16")
    assert fr16.dtype == torch.float32  # float32 out of a bfloat16 encoder
    assert not torch.equal(fr16, fr32)  # the switch really changes the arithmetic ...
    rel = (fr16 - fr32).norm() / fr32.norm()
    assert rel < 2e-2  # ... to bfloat16 rounding, not to something else
    torch.testing.assert_close(out16.value, out32.value, atol=5e-2, rtol=5e-2)
    for name, g in g32.items():
        if g.norm() > 1e-6:
            cos = F.cosine_similarity(g.flatten(), g16[name].flatten(), dim=0)
            assert cos > 0.99, (name, float(cos))


def test_set_encoder_precision_counts_encoders_and_rejects_unknown():
    assert set_encoder_precision(build_model({"name": "alvo"}), "bf16") == 1
    with pytest.raises(ConfigError, match="precision"):
        set_encoder_precision(build_model({"name": "drlth"}), "fp16")


def test_channels_last_weights_round_trip_through_safetensors(tmp_path, gen):
    torch.manual_seed(0)
    model = build_model({"name": "drlth"}).eval()
    back = load_model(save_model(model, tmp_path / "m")).eval()
    fpv = (torch.rand(2, 84, 84, generator=gen) > 0.5).to(torch.uint8)
    bev = (torch.rand(2, 64, 64, generator=gen) > 0.5).to(torch.uint8)
    with torch.no_grad():
        for a, b in zip(model.encode(fpv, bev), back.encode(fpv, bev), strict=True):
            assert torch.equal(a, b)
