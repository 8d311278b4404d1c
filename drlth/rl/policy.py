"""A trained network as a :class:`~drlth.planners` -style ``Policy`` (evaluation, deployment).

:class:`TrainedPolicy` follows the protocol of docs/ARCHITECTURE.md (``name``,
``obs_keys``, ``reset(seed)``, ``act(obs) -> (2,) float32``) and exposes
``last_alphas`` (3,) after each ``act``: the GHAM fusion weights of Eq. 22-24
(NaN for a model without GHAM). It acts with the mean of the Gaussian policy
(deterministic evaluation), clipped to the action bounds.

It keeps the frame embeddings of the episode (:class:`drlth.history.FrameHistory`)
and encodes only the newest frame per step, exactly as the trainer does while
collecting: it accepts observations with any history length (``T = 6`` stacks
from ``gymnasium.make``, or ``T = 1``) and reads only their newest frame, so the
windows it forms equal the env's own stacks (padding repeats the episode's first
frame). It must therefore see every step of an episode, from ``reset`` on.

:func:`export_policy` writes the small, shippable form of a trained network:
``config.json`` + ``model.safetensors`` (no optimizer or trainer state), plus
an optional ``training.json`` of provenance.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from drlth.envs.robot import V_MAX, W_MAX
from drlth.history import FrameHistory
from drlth.rl.ppo import torch_threads

__all__ = ["TrainedPolicy", "export_policy", "load_trained_policy"]


class TrainedPolicy:
    """Deterministic acting with a ``drlth.models`` network, one environment at a time.

    :param model: a network following the ``drlth.models`` contract (``encode``,
        ``forward_features``, ``cfg.history``).
    :param name: method name of evaluation records.
    :param threads: torch threads while acting (one frame per call is fastest on 1).
    """

    obs_keys: tuple[str, ...] = ("fpv", "bev", "velocity", "goal")

    def __init__(self, model: torch.nn.Module, name: str = "drlth", threads: int = 1) -> None:
        self.model = model.eval()
        self.name = name
        self.threads = threads
        cfg = getattr(model, "cfg", None)
        self.history = int(getattr(cfg, "history", 6))
        # the model's own bounds (its mean is inside them already); the default robot's otherwise
        v_max = float(getattr(cfg, "v_max", V_MAX))
        w_max = float(getattr(cfg, "w_max", W_MAX))
        self.low = np.array([0.0, -w_max], np.float32)
        self.high = np.array([v_max, w_max], np.float32)
        self.last_alphas: np.ndarray | None = None
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (``seed`` is unused: acting is deterministic)."""
        self._fr = FrameHistory(self.history)
        self._fl = FrameHistory(self.history)
        self.last_alphas = None

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The mean action (v [m/s], w [rad/s]) float32 (2,) for one observation.

        :param obs: ``fpv`` [T, 84, 84] or [84, 84] uint8, ``bev`` [T, 64, 64] or
            [64, 64], ``velocity`` (2,), ``goal`` (3,).
        """
        fpv = np.asarray(obs["fpv"])
        bev = np.asarray(obs["bev"])
        fpv = fpv.reshape(-1, *fpv.shape[-2:])[-1:]  # [1, 84, 84] newest frame
        bev = bev.reshape(-1, *bev.shape[-2:])[-1:]
        vel = np.asarray(obs["velocity"], np.float32).reshape(1, 2)
        goal = np.asarray(obs["goal"], np.float32).reshape(1, 3)
        with torch_threads(self.threads), torch.inference_mode():
            fr, fl = self.model.encode(
                torch.from_numpy(np.ascontiguousarray(fpv)),
                torch.from_numpy(np.ascontiguousarray(bev)),
            )
            fr_seq = self._fr.push(fr)  # first push fills the window with the first frame
            fl_seq = self._fl.push(fl)
            out = self.model.forward_features(
                fr_seq, fl_seq, torch.from_numpy(vel), torch.from_numpy(goal)
            )
            mean = out.mean[0].numpy().astype(np.float32)
            alphas = out.extras.get("alphas")
        self.last_alphas = (
            np.full(3, np.nan) if alphas is None else alphas.numpy().astype(np.float64).reshape(3)
        )
        return np.clip(mean, self.low, self.high)


def load_trained_policy(path: str | Path, threads: int = 1) -> TrainedPolicy:
    """The deterministic policy of a PPO-family checkpoint directory (the ``ppo`` loader of
    :func:`drlth.policies.load_policy`, which evaluation and deployment call).

    Accepts a shipped policy (``config.json`` + ``model.safetensors``, see
    :func:`export_policy`), a trainer checkpoint (``state.json``) or a run
    directory (its newest intact checkpoint). Loading never unpickles.

    :raises CheckpointError: when the directory holds no usable network.
    """
    from drlth.models.checkpoint import load_model

    path = Path(path)
    model = load_model(path)
    return TrainedPolicy(model, name=path.name or "drlth", threads=threads)


def export_policy(
    source: str | Path, out_dir: str | Path, provenance: dict[str, Any] | None = None
) -> Path:
    """Write the network of ``source`` (checkpoint or run directory) to ``out_dir``.

    ``out_dir`` gets ``config.json`` (the model config), ``model.safetensors``
    (weights only) and, when given, ``training.json`` (``provenance``: run,
    steps, wall time, evaluation...).

    :returns: ``out_dir``.
    """
    from drlth.models.checkpoint import load_model, save_model

    out = save_model(load_model(source), out_dir)
    if provenance is not None:
        (out / "training.json").write_text(json.dumps(provenance, indent=2, allow_nan=False))
    return out
