"""ERFNet: parameter count, shapes, the 84 -> 88 -> 84 pad/crop alignment, input checks."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F
from torch import nn

from drlth.errors import ConfigError, SensorDataError
from drlth.perception.erfnet import (
    ENCODER_DILATIONS,
    ERFNet,
    ERFNetConfig,
    NonBottleneck1D,
    PadCrop,
    count_parameters,
    crop_padding,
    pad_offsets,
    pad_to_multiple,
)


def test_erfnet_parameter_count_is_the_papers_2_06m():
    model = ERFNet()
    n = count_parameters(model)
    bn = sum(p.numel() for m in model.modules() if isinstance(m, nn.BatchNorm2d)
             for p in m.parameters())  # fmt: skip
    assert n == 2_063_086
    assert bn == 6_592  # BN scale + shift; running statistics are buffers
    assert n - bn == 2_056_494
    assert round(n / 1e6, 2) == 2.06
    # the class count only changes the last transposed conv: 16 * C * 2 * 2 + C
    assert count_parameters(ERFNet(ERFNetConfig(num_classes=20))) == n + 18 * (16 * 4 + 1)


def test_erfnet_layout_and_dropout():
    model = ERFNet()
    enc = list(model.net.core.encoder.layers)
    blocks = [m for m in enc if isinstance(m, NonBottleneck1D)]
    assert len(enc) == 16 and len(blocks) == 13
    assert [b.conv3x1_2.dilation[0] for b in blocks] == [1] * 5 + list(ENCODER_DILATIONS)
    assert [b.conv1x3_2.dilation[1] for b in blocks] == [1] * 5 + list(ENCODER_DILATIONS)
    drops = [b.dropout.p for b in blocks]
    assert drops == [0.03] * 5 + [0.3] * 8
    dec = model.net.core.decoder
    assert not any(isinstance(m, nn.Dropout2d) for m in dec.modules())
    assert dec.output.kernel_size == (2, 2) and dec.output.stride == (2, 2)


def test_erfnet_shapes_84_in_84_out():
    model = ERFNet().eval()
    x = torch.rand(2, 3, 84, 84)
    with torch.no_grad():
        assert model(x).shape == (2, 2, 84, 84)
        core = model.net.core
        z = core.encoder(torch.zeros(2, 3, 88, 88))
        assert z.shape == (2, 128, 11, 11)
        assert core.decoder(z).shape == (2, 2, 88, 88)
        # other sizes are padded to a multiple of 8 and cropped back
        assert model(torch.rand(1, 3, 50, 61)).shape == (1, 2, 50, 61)


def test_pad_offsets_are_symmetric():
    assert pad_offsets(84, 84) == (2, 2, 2, 2)
    assert pad_offsets(88, 80) == (0, 0, 0, 0)
    assert pad_offsets(85, 81) == (1, 2, 3, 4)  # 85 -> 88, 81 -> 88; odd pixel bottom/right
    x = torch.rand(1, 3, 84, 84)
    xp, off = pad_to_multiple(x)
    assert xp.shape[-2:] == (88, 88)
    assert torch.equal(xp[..., 2:86, 2:86], x)
    assert xp[..., :2, :].abs().sum() == 0 and xp[..., 86:, :].abs().sum() == 0
    assert torch.equal(crop_padding(xp, off), x)


def test_padcrop_keeps_pixel_alignment():
    """With a local, shift-equivariant core, padding + core + crop must equal the core on the
    unpadded image: a crop offset off by one pixel shifts the output and fails this."""
    torch.manual_seed(3)
    conv = nn.Conv2d(3, 2, 3, padding=1)  # an asymmetric random kernel sees any shift
    x = torch.rand(2, 3, 84, 84)
    with torch.no_grad():
        ref = conv(x)
        out = PadCrop(conv, 8)(x)
        assert torch.equal(PadCrop(nn.Identity(), 8)(x), x)
        shifted = crop_padding(conv(pad_to_multiple(x)[0]), (1, 3, 2, 2))
    assert out.shape == ref.shape
    torch.testing.assert_close(out, ref, atol=1e-6, rtol=0)
    assert (shifted - ref).abs().max() > 1e-2  # the test can fail


def test_erfnet_forward_is_normalise_pad_core_crop():
    model = ERFNet().eval()
    x = torch.rand(1, 3, 84, 84)
    mean = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
    std = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)
    with torch.no_grad():
        manual = model.net.core(F.pad((x - mean) / std, (2, 2, 2, 2)))[..., 2:86, 2:86]
        torch.testing.assert_close(model(x), manual, atol=0, rtol=0)


def test_non_bottleneck_1d_is_residual():
    block = NonBottleneck1D(8, dilation=4, dropout=0.0).eval()
    with torch.no_grad():
        for conv in (block.conv1x3_2,):
            conv.weight.zero_()
            conv.bias.zero_()
        block.bn2.bias.zero_()
        x = torch.randn(1, 8, 10, 10)
        torch.testing.assert_close(block(x), F.relu(x))  # the residual branch is zero


def test_erfnet_bad_input_is_a_clear_error():
    model = ERFNet().eval()
    x = torch.rand(1, 3, 84, 84)
    x[0, 1, 5, 5] = float("nan")
    with pytest.raises(SensorDataError, match="NaN"):
        model(x)
    with pytest.raises(SensorDataError, match=r"\[B, 3, H, W\]"):
        model(torch.rand(1, 4, 84, 84))
    with pytest.raises(SensorDataError, match="uint8"):
        model(torch.zeros(1, 3, 84, 84, dtype=torch.uint8))
    with pytest.raises(ConfigError, match="dropout_64"):
        ERFNetConfig(dropout_64=1.5)
