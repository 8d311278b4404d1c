"""ONNX export of the perception networks (TorchScript exporter, dynamic batch).

* ERFNet: input ``image`` float [B, 3, Y, X] in [0, 1], output ``logits`` [B, C, Y, X];
  opset 17, like the policy export (:mod:`drlth.deploy.onnx_export`).
* BEV network: inputs ``points`` float [B, P, F] and ``mask`` bool [B, P] (dynamic B and P),
  output ``logits`` [B, 1, S, S]. *Decision*: opset 18, the first whose ``ScatterND`` has
  ``reduction="max"``. The scatter-max and the point count are exported as ``ScatterND``
  (one index per point, a row of features each), not as the ``ScatterElements`` that
  ``scatter_reduce`` gives: ONNX Runtime ran that one 40x slower on a 28,800-point scan. The
  exported scatter includes the zero grid in the max (ONNX cannot leave it out), which is
  the same result because the point features are ``>= 0``
  (:func:`drlth.perception.bevnet.scatter_max`).

The input checks of the networks (shapes, NaN) are Python and are not in the graph.
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import torch
from torch import nn

from drlth.perception.bevnet import BevNet
from drlth.perception.erfnet import ERFNet

ERFNET_OPSET = 17
BEVNET_OPSET = 18


def _export(
    model: nn.Module,
    args: tuple[torch.Tensor, ...],
    input_names: list[str],
    dynamic_axes: dict[str, dict[int, str]],
    opset: int,
    out: str | Path | None,
) -> bytes:
    buf = io.BytesIO()
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # legacy-exporter deprecation and tracer notes
            torch.onnx.export(
                model,
                args,
                buf,
                input_names=input_names,
                output_names=["logits"],
                dynamic_axes=dynamic_axes,
                opset_version=opset,
                dynamo=False,
            )
    finally:
        model.train(was_training)
    data = buf.getvalue()
    if out is not None:
        Path(out).write_bytes(data)
    return data


def export_erfnet(model: ERFNet, out: str | Path | None = None, opset: int = ERFNET_OPSET) -> bytes:
    """ERFNet as ONNX (input ``image`` at the config's size, dynamic batch); returns the bytes
    and writes them to ``out`` when given."""
    cfg = model.cfg
    image = torch.rand(2, cfg.in_channels, cfg.image_height, cfg.image_width)
    dyn = {"image": {0: "batch"}, "logits": {0: "batch"}}
    return _export(model, (image,), ["image"], dyn, opset, out)


def export_bevnet(model: BevNet, out: str | Path | None = None, opset: int = BEVNET_OPSET) -> bytes:
    """The BEV network as ONNX (inputs ``points``, ``mask``; dynamic batch and point count)."""
    cfg = model.cfg
    half = model.half_extent
    points = (torch.rand(2, 64, cfg.point_features) * 2 - 1) * half
    mask = torch.ones(2, 64, dtype=torch.bool)
    dyn = {
        "points": {0: "batch", 1: "points"},
        "mask": {0: "batch", 1: "points"},
        "logits": {0: "batch"},
    }
    return _export(model, (points, mask), ["points", "mask"], dyn, opset, out)
