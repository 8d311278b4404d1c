"""ONNX Runtime sessions, opened one way for every exported network: the policy actor
(:mod:`drlth.deploy.runtime`), the learned perception of the environments
(:mod:`drlth.envs.perception`) and of the robot (:mod:`drlth.deploy.perception`), and the
benchmarks. Torch-free; ``onnxruntime`` is imported when a session is opened.
"""

from __future__ import annotations

from pathlib import Path

from drlth.errors import CheckpointError


def open_session(
    model: str | Path | bytes, threads: int = 1, providers: list | None = None, quiet: bool = False
):
    """An ONNX Runtime session of ``model`` (a path or the bytes) with ``threads`` intra-op
    threads; ``quiet`` silences the per-run warnings (the exporter's shape hints of dynamic
    axes).

    :raises CheckpointError: the file is missing or ONNX Runtime cannot load it.
    """
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    if quiet:
        opts.log_severity_level = 3
    src = model if isinstance(model, bytes) else str(model)
    if not isinstance(model, bytes) and not Path(model).is_file():
        raise CheckpointError(f"ONNX model not found: {model}")
    try:
        return ort.InferenceSession(src, opts, providers=providers or ["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own, unexported exception types
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointError(f"ONNX Runtime cannot load the model: {first}") from None
