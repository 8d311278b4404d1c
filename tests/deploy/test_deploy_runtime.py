"""Execution providers in the robot's order of preference, with the TensorRT engine cache."""

from drlth.deploy.runtime import session_providers

ALL = ["TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider"]


def test_tensorrt_cuda_cpu_in_order_with_the_engine_cache():
    p = session_providers(("tensorrt", "cuda", "cpu"), engine_cache="/var/cache/trt", available=ALL)
    assert [x if isinstance(x, str) else x[0] for x in p] == ALL
    trt_opts = p[0][1]
    assert trt_opts["trt_engine_cache_enable"] is True
    assert trt_opts["trt_engine_cache_path"] == "/var/cache/trt"


def test_missing_providers_are_skipped_and_cpu_is_always_last():
    assert session_providers(("tensorrt", "cuda", "cpu"), available=["CPUExecutionProvider"]) == [
        "CPUExecutionProvider"
    ]
    # CUDA only: no TensorRT options; CPU appended even when not asked for
    assert session_providers(("tensorrt", "cuda"), available=ALL[1:]) == ALL[1:]
    assert session_providers(("tensorrt",), available=ALL) == [ALL[0], ALL[2]]
    assert session_providers(("cpu", "cpu"), available=ALL) == ["CPUExecutionProvider"]


def test_this_machine_gets_the_cpu_provider():
    import onnxruntime as ort

    p = session_providers(("tensorrt", "cuda", "cpu"))
    assert p[-1] == "CPUExecutionProvider"
    assert all((x if isinstance(x, str) else x[0]) in ort.get_available_providers() for x in p)
