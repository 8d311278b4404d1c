"""``drlth export``: write the acting step of a policy network as an ONNX file."""

from __future__ import annotations

import argparse


def _handler(args: argparse.Namespace) -> int:
    import numpy as np
    import torch

    from drlth.deploy.onnx_export import OnnxActor, export_onnx
    from drlth.errors import ConfigError
    from drlth.models import build_model
    from drlth.paths import output_file
    from drlth.policies import load_network

    output_file(args.out, (".onnx",), "--out")

    if (args.checkpoint is None) == (args.model is None):
        raise ConfigError("give exactly one of --checkpoint DIR or --model NAME")
    if args.checkpoint:
        model = load_network(args.checkpoint)
    else:
        torch.manual_seed(args.seed)
        model = build_model(args.model)
    model.eval()
    data = export_onnx(model, args.out, opset=args.opset)
    # Smoke check: ONNX Runtime against eager PyTorch on one random step.
    rng = np.random.default_rng(args.seed)
    x = (
        (rng.random((1, 84, 84)) < 0.5).astype(np.uint8),
        (rng.random((1, 64, 64)) < 0.5).astype(np.uint8),
        np.array([[1.0, 0.2]], np.float32),
        np.array([[5.0, 0.8, 0.6]], np.float32),
    )
    mean_ort, _ = OnnxActor(data).step(*x)
    with torch.no_grad():
        mean_pt = model.step(model.new_cache(1), *(torch.from_numpy(a) for a in x)).mean.numpy()
    err = float(np.abs(mean_ort - mean_pt).max())
    print(
        f"wrote {args.out} ({len(data) / 1e6:.1f} MB, {model.cfg.name}); |ORT - torch| = {err:.1e}"
    )
    return 0


def register(sub) -> None:
    """Add the ``export`` sub-command."""
    p = sub.add_parser("export", help="export a policy's acting step to ONNX")
    p.add_argument("--checkpoint", default=None, help="checkpoint directory (safetensors + JSON)")
    p.add_argument("--model", default=None, help="registered model name, freshly initialised")
    p.add_argument("--out", required=True, help="output .onnx file")
    p.add_argument("--opset", type=int, default=17, help="ONNX opset (default 17)")
    p.add_argument("--seed", type=int, default=0, help="seed of a fresh model and the check")
    p.set_defaults(func=_handler)
