"""ONNX export of the acting path (one incremental step with cached embeddings) and its runner.

The exported graph is :class:`ActingStep`:

inputs
    ``fpv`` uint8 [B, 84, 84], ``bev`` uint8 [B, 64, 64] (newest frame, masks {0,1}),
    ``fr_cache`` / ``fl_cache`` float32 [B, T, F] (previous windows, oldest first),
    ``velocity`` float32 [B, 2] (v [m/s], w [rad/s]), ``goal`` float32 [B, 3]
    (distance [m], cos, sin of the bearing), ``reset`` bool [B] (frame starts an episode).
outputs
    ``mean`` float32 [B, 2] (v, w action means), ``value`` float32 [B],
    ``fr_cache_out`` / ``fl_cache_out`` float32 [B, T, F] (windows to feed back next step).

B is dynamic. :class:`OnnxActor` runs such a file with ONNX Runtime and keeps the caches.
"""

from __future__ import annotations

import io
from pathlib import Path

import torch
from torch import nn

from drlth.deploy.runtime import OnnxActor  # noqa: F401  (re-exported; torch-free)
from drlth.history import shift_in

INPUT_NAMES = ("fpv", "bev", "fr_cache", "fl_cache", "velocity", "goal", "reset")
OUTPUT_NAMES = ("mean", "value", "fr_cache_out", "fl_cache_out")


class ActingStep(nn.Module):
    """The acting path of a DRL-TH-family model as a pure function of tensors (for export)."""

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.model = model

    def forward(
        self,
        fpv: torch.Tensor,
        bev: torch.Tensor,
        fr_cache: torch.Tensor,
        fl_cache: torch.Tensor,
        velocity: torch.Tensor,
        goal: torch.Tensor,
        reset: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Shapes: see the module docstring."""
        fr, fl = self.model.encode(fpv, bev)  # [B, F] each
        fr_seq = shift_in(fr_cache, fr, reset)  # [B, T, F]
        fl_seq = shift_in(fl_cache, fl, reset)
        out = self.model.forward_features(fr_seq, fl_seq, velocity, goal)
        return out.mean, out.value, fr_seq, fl_seq


def example_inputs(model: nn.Module, batch: int = 1) -> tuple[torch.Tensor, ...]:
    """Zero inputs of the right dtypes and shapes for :class:`ActingStep` (used for tracing)."""
    t, f = model.cfg.history, model.cfg.feature_dim
    return (
        torch.zeros(batch, 84, 84, dtype=torch.uint8),
        torch.zeros(batch, 64, 64, dtype=torch.uint8),
        torch.zeros(batch, t, f),
        torch.zeros(batch, t, f),
        torch.zeros(batch, 2),
        torch.zeros(batch, 3),
        torch.ones(batch, dtype=torch.bool),
    )


def export_onnx(model: nn.Module, out: str | Path | None = None, opset: int = 17) -> bytes:
    """Export the acting step of ``model`` to ONNX (TorchScript exporter, dynamic batch).

    :param model: a model with ``encode``, ``forward_features`` and ``cfg`` (DRL-TH family).
    :param out: file to write; the serialised model is returned either way.
    :returns: the ONNX model bytes.
    """
    import warnings

    step = ActingStep(model).eval()
    buf = io.BytesIO()
    dyn = {name: {0: "batch"} for name in (*INPUT_NAMES, *OUTPUT_NAMES)}
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # legacy-exporter deprecation and tracer notes
        torch.onnx.export(
            step,
            example_inputs(model, 2),
            buf,
            input_names=list(INPUT_NAMES),
            output_names=list(OUTPUT_NAMES),
            dynamic_axes=dyn,
            opset_version=opset,
            dynamo=False,
        )
    data = buf.getvalue()
    if out is not None:
        Path(out).write_bytes(data)
    return data
