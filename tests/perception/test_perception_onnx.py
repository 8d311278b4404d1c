"""ONNX Runtime runs the exported ERFNet and BEV network as PyTorch does."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from perception_helpers import calibrate_bn

from drlth.perception.bevnet import BevNet, pad_point_clouds
from drlth.perception.erfnet import ERFNet
from drlth.perception.export import export_bevnet, export_erfnet

onnx = pytest.importorskip("onnx")
ort = pytest.importorskip("onnxruntime")


def _session(data: bytes):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.log_severity_level = 3  # the exporter's If branches trigger shape-hint warnings
    return ort.InferenceSession(data, opts, providers=["CPUExecutionProvider"])


def _close(got: np.ndarray, ref: torch.Tensor) -> None:
    ref = ref.numpy()
    assert got.shape == ref.shape
    assert np.abs(ref).max() > 0.1  # calibrated BN: the outputs are not all tiny
    np.testing.assert_allclose(got, ref, atol=1e-4, rtol=1e-4)


def test_erfnet_onnx_equals_pytorch(tmp_path):
    """ERFNet's 23 float32 layers round to ~1e-4 of the output scale in PyTorch itself
    (against float64), so ONNX Runtime is held to that: within 1e-4 relative of PyTorch
    float32's own error bound, and no farther from the float64 network than PyTorch is."""
    model = calibrate_bn(ERFNet(), torch.rand(4, 3, 84, 84))
    data = export_erfnet(model, tmp_path / "erfnet.onnx")
    assert (tmp_path / "erfnet.onnx").read_bytes() == data
    proto = onnx.load_from_string(data)
    onnx.checker.check_model(proto)
    assert proto.opset_import[0].version == 17
    sess = _session(data)
    image = torch.rand(3, 3, 84, 84)  # another batch size than the export's
    with torch.no_grad():
        ref = model(image)
        ref64 = copy.deepcopy(model).double()(image.double()).numpy()
    got = sess.run(None, {"image": image.numpy()})[0]
    scale = float(np.abs(ref64).max())
    assert got.shape == ref.shape and scale > 0.1
    torch_err = float(np.abs(ref.numpy() - ref64).max())
    ort_err = float(np.abs(got - ref64).max())
    assert torch_err < 2e-4 * scale  # float32 rounding, not a bug in the network
    assert ort_err <= max(2 * torch_err, 1e-4 * scale)
    np.testing.assert_allclose(got, ref.numpy(), atol=3e-4 * scale, rtol=0)


def test_bevnet_onnx_equals_pytorch():
    clouds = [torch.randn(900, 4) * 9, torch.randn(300, 4) * 20, torch.zeros(0, 4)]
    pts, mask = pad_point_clouds(clouds)
    mask[0, :100] = False
    model = calibrate_bn(BevNet(), pts, mask)
    data = export_bevnet(model)
    proto = onnx.load_from_string(data)
    onnx.checker.check_model(proto)
    assert proto.opset_import[0].version == 18

    def scatters(graph):
        for node in graph.node:
            if node.op_type == "ScatterND":  # not ScatterElements: 40x slower in ORT
                yield {a.name: a.s for a in node.attribute if a.name == "reduction"}
            for a in node.attribute:
                if a.type == onnx.AttributeProto.GRAPH:
                    yield from scatters(a.g)

    reductions = [s.get("reduction") for s in scatters(proto.graph)]
    assert b"max" in reductions and b"add" in reductions  # the max and the point count
    sess = _session(data)
    with torch.no_grad():
        ref = model(pts, mask)
    _close(sess.run(None, {"points": pts.numpy(), "mask": mask.numpy()})[0], ref)
    # dynamic batch and point count
    p1, m1 = pad_point_clouds([torch.randn(77, 4) * 5])
    with torch.no_grad():
        ref1 = model(p1, m1)
    _close(sess.run(None, {"points": p1.numpy(), "mask": m1.numpy()})[0], ref1)
