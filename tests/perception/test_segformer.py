"""The SegFormer teacher: MiT-b0 from a config, local weights only, the missing-extra error."""

from __future__ import annotations

import sys

import pytest
import torch
import torch.nn.functional as F

from drlth.errors import CheckpointError
from drlth.perception.segformer import (
    MissingExtraError,
    SegformerTeacher,
    SegformerTeacherConfig,
    load_local_segformer,
)

#: A tiny SegFormer for the tests that need one saved and loaded (fast).
TINY = SegformerTeacherConfig(
    num_labels=3,
    hidden_sizes=(8, 16),
    depths=(1, 1),
    num_attention_heads=(1, 2),
    sr_ratios=(2, 1),
    patch_sizes=(7, 3),
    strides=(4, 2),
    mlp_ratios=(2, 2),
    decoder_hidden_size=16,
)


def test_missing_transformers_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "transformers", None)  # import transformers -> ImportError
    with pytest.raises(MissingExtraError, match=r"'perception' extra.*drlth\[perception\]"):
        SegformerTeacher()
    assert issubclass(MissingExtraError, ImportError)


def test_hub_names_are_refused(tmp_path):
    with pytest.raises(CheckpointError, match="model-hub name"):
        load_local_segformer("nvidia/segformer-b0-finetuned-cityscapes-1024-1024")
    with pytest.raises(CheckpointError, match="not a local directory"):
        load_local_segformer(tmp_path / "missing")
    with pytest.raises(CheckpointError, match="no config.json"):
        load_local_segformer(tmp_path)
    (tmp_path / "config.json").write_text("{}")
    (tmp_path / "pytorch_model.bin").write_bytes(b"\x80\x04pickle")
    with pytest.raises(CheckpointError, match="pickled .bin weights are not"):
        load_local_segformer(tmp_path)


def test_mit_b0_parameter_count_and_output_size():
    pytest.importorskip("transformers")
    teacher = SegformerTeacher().eval()
    n = sum(p.numel() for p in teacher.parameters())
    assert n == 3_714_658 and round(n / 1e6, 1) == 3.7
    hf = teacher.model.config
    assert list(hf.hidden_sizes) == [32, 64, 160, 256] and list(hf.depths) == [2, 2, 2, 2]
    image = torch.rand(1, 3, 64, 96)
    with torch.no_grad():
        logits = teacher(image)
        raw = teacher.model(pixel_values=(image - teacher.mean) / teacher.std).logits
    assert raw.shape == (1, 2, 16, 24)  # SegFormer predicts at 1/4 size
    assert logits.shape == (1, 2, 64, 96)
    up = F.interpolate(raw, size=(64, 96), mode="bilinear", align_corners=False)
    torch.testing.assert_close(logits, up)


def test_local_weights_round_trip(tmp_path):
    transformers = pytest.importorskip("transformers")
    hf = transformers.SegformerForSemanticSegmentation(
        transformers.SegformerConfig(**TINY.hf_kwargs())
    ).eval()
    hf.save_pretrained(tmp_path)  # config.json + model.safetensors, as a user would hold
    assert (tmp_path / "model.safetensors").is_file()
    teacher = load_local_segformer(tmp_path)
    assert teacher.cfg == TINY and not teacher.training
    image = torch.rand(2, 3, 32, 32)
    with torch.no_grad():
        ref = SegformerTeacher(TINY, model=hf)(image)
        torch.testing.assert_close(teacher(image), ref)
    assert ref.shape == (2, 3, 32, 32)
