"""Helpers of the perception-network tests."""

from __future__ import annotations

import torch
from torch import nn


def calibrate_bn(model: nn.Module, *inputs: torch.Tensor) -> nn.Module:
    """Give every BatchNorm the batch statistics of ``inputs`` (one train-mode pass with
    cumulative averaging) and return the model in eval mode, so that its activations, and
    so any export error, are of order one rather than hidden under tiny outputs."""
    for m in model.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm):
            m.reset_running_stats()
            m.momentum = None
    model.train()
    with torch.no_grad():
        model(*inputs)
    return model.eval()
