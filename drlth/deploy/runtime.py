"""Torch-free ONNX Runtime execution of an exported acting step (see :mod:`.onnx_export`).

:class:`OnnxActor` keeps the incremental frame caches; :func:`session_providers` orders
the execution providers TensorRT, CUDA, CPU as a robot's computer offers them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drlth.errors import SensorDataError
from drlth.onnxrt import open_session  # noqa: F401  (re-exported here)

INPUT_NAMES = ("fpv", "bev", "fr_cache", "fl_cache", "velocity", "goal", "reset")

#: Provider names of ONNX Runtime for the robot YAML's short names.
PROVIDER_NAMES = {
    "tensorrt": "TensorrtExecutionProvider",
    "cuda": "CUDAExecutionProvider",
    "cpu": "CPUExecutionProvider",
}


def session_providers(
    wanted: tuple[str, ...] = ("cpu",), engine_cache: str | None = None, available=None
) -> list:
    """The ``providers`` argument of an ``InferenceSession``: ``wanted`` in order, those
    this ONNX Runtime build lacks left out, CPU always last. TensorRT gets FP16 and its
    engine cache (``trt_engine_cache_enable``, ``trt_engine_cache_path``) when
    ``engine_cache`` is set, so the engine is built once, not at every start.
    """
    if available is None:
        import onnxruntime as ort

        available = ort.get_available_providers()
    out: list = []
    for short in wanted:
        name = PROVIDER_NAMES[short]
        if name not in available or name in [p if isinstance(p, str) else p[0] for p in out]:
            continue
        if short == "tensorrt" and engine_cache:
            out.append(
                (
                    name,
                    {
                        "trt_engine_cache_enable": True,
                        "trt_engine_cache_path": str(engine_cache),
                        "trt_fp16_enable": True,
                    },
                )
            )
        else:
            out.append(name)
    if "CPUExecutionProvider" not in out:
        out.append("CPUExecutionProvider")
    return out


class OnnxActor:
    """Incremental acting with an exported model in ONNX Runtime; keeps the frame caches.

    :param model: path to an ``.onnx`` file or its bytes.
    :param num_envs: E, environments stepped together.
    :param threads: intra-op threads of ONNX Runtime (1 for a deterministic latency).
    :param providers: execution providers (:func:`session_providers`); CPU by default.
    """

    def __init__(
        self,
        model: str | Path | bytes,
        num_envs: int = 1,
        threads: int = 1,
        providers: list | None = None,
    ) -> None:
        self.session = open_session(model, threads, providers)
        shape = self.session.get_inputs()[INPUT_NAMES.index("fr_cache")].shape
        self.history, self.dim = int(shape[1]), int(shape[2])
        self.fr = np.zeros((num_envs, self.history, self.dim), np.float32)
        self.fl = np.zeros_like(self.fr)
        self.filled = np.zeros(num_envs, bool)

    def reset(self, env_ids: np.ndarray | list[int] | None = None) -> None:
        """Empty the windows of ``env_ids`` (all when None)."""
        if env_ids is None:
            self.filled[:] = False
        else:
            self.filled[np.asarray(env_ids)] = False

    def step(
        self,
        fpv: np.ndarray,
        bev: np.ndarray,
        velocity: np.ndarray,
        goal: np.ndarray,
        reset: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One acting step. fpv [E, 84, 84], bev [E, 64, 64] uint8; velocity [E, 2]; goal [E, 3].

        :returns: (mean [E, 2], value [E]).
        :raises SensorDataError: on a wrong shape or a non-finite velocity / goal.
        """
        e = self.fr.shape[0]
        if fpv.shape != (e, 84, 84) or bev.shape != (e, 64, 64):
            raise SensorDataError(
                f"expected fpv ({e}, 84, 84) and bev ({e}, 64, 64), got {fpv.shape}, {bev.shape}"
            )
        velocity = np.asarray(velocity, np.float32).reshape(e, 2)
        goal = np.asarray(goal, np.float32).reshape(e, 3)
        if not (np.isfinite(velocity).all() and np.isfinite(goal).all()):
            raise SensorDataError("velocity or goal holds NaN or inf")
        first = ~self.filled if reset is None else (~self.filled | np.asarray(reset, bool))
        feed = {
            "fpv": np.ascontiguousarray(fpv, dtype=np.uint8),
            "bev": np.ascontiguousarray(bev, dtype=np.uint8),
            "fr_cache": self.fr,
            "fl_cache": self.fl,
            "velocity": velocity,
            "goal": goal,
            "reset": first,
        }
        mean, value, self.fr, self.fl = self.session.run(None, feed)
        self.filled[:] = True
        return mean, value
