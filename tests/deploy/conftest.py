"""Shared fixtures of the deployment tests: the shipped policy exported to ONNX once."""

from pathlib import Path

import pytest

CHECKPOINT = Path(__file__).resolve().parents[2] / "checkpoints" / "drlth-town02"


@pytest.fixture(scope="session")
def onnx_path(tmp_path_factory) -> Path:
    """The shipped checkpoint's acting step as an .onnx file (exported with torch once)."""
    from drlth.deploy.onnx_export import export_onnx
    from drlth.models.checkpoint import load_model

    out = tmp_path_factory.mktemp("onnx") / "drlth-town02.onnx"
    export_onnx(load_model(CHECKPOINT).eval(), out)
    return out
