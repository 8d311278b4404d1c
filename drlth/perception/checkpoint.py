"""Perception checkpoints in drlth's one format (:mod:`drlth.checkpoint`): safetensors + JSON.

A network is written with :func:`drlth.checkpoint.save_checkpoint` (atomic, digests, a
``latest`` pointer) and its ``state.json`` holds ``"algo": "perception"`` (so the policy
loaders refuse it with a clear message), ``"network"`` (a key of :data:`NETWORKS`) and
``"config"`` (the network's config dataclass as JSON). Reading goes through
:func:`drlth.checkpoint.load_checkpoint`: nothing is unpickled, digests and finiteness are
checked, and the config is parsed strictly (:func:`drlth.config.load_dataclass`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from torch import nn

from drlth.checkpoint import checkpoint_dir, load_checkpoint, save_checkpoint
from drlth.config import load_dataclass, to_dict
from drlth.errors import CheckpointError, ConfigError
from drlth.perception.bevnet import BevNet, BevNetConfig
from drlth.perception.erfnet import ERFNet, ERFNetConfig
from drlth.perception.segformer import SegformerTeacher, SegformerTeacherConfig

ALGO = "perception"

#: network name -> (config class, builder).
NETWORKS: dict[str, tuple[type, Callable[[Any], nn.Module]]] = {
    "erfnet": (ERFNetConfig, ERFNet),
    "bevnet": (BevNetConfig, BevNet),
    "segformer": (SegformerTeacherConfig, SegformerTeacher),
}


def network_name(model: nn.Module) -> str:
    """The :data:`NETWORKS` key of ``model``'s class."""
    for name, (_, builder) in NETWORKS.items():
        if type(model) is builder:
            return name
    raise ConfigError(f"{type(model).__name__} is not a perception network ({list(NETWORKS)})")


def save_network(
    model: nn.Module,
    root: str | Path,
    name: str = "network",
    optimizer_state: dict[str, Any] | None = None,
    state: dict[str, Any] | None = None,
    keep: int | None = None,
    arrays: dict[str, Any] | None = None,
) -> Path:
    """Write ``model`` (and optionally its optimizer, JSON-able trainer ``state`` and numpy
    ``arrays`` such as RNG states) as the checkpoint ``root/name``; returns its directory."""
    doc = dict(state or {})
    doc.update(algo=ALGO, network=network_name(model), config=to_dict(model.cfg))
    return save_checkpoint(
        root,
        name,
        model.state_dict(),
        optimizer_state or {"state": {}, "param_groups": []},
        arrays or {},
        doc,
        keep=keep,
    )


def load_network(path: str | Path) -> nn.Module:
    """The network of a perception checkpoint (or of a run's newest one), in eval mode.

    :raises CheckpointError: not a perception checkpoint, unknown network, bad config, or
        weights that do not fit it (plus everything :func:`load_checkpoint` refuses).
    """
    ckpt = load_checkpoint(checkpoint_dir(path))
    st = ckpt.state
    if st.get("algo") != ALGO:
        raise CheckpointError(
            f"checkpoint {ckpt.path} is not a perception checkpoint (algo {st.get('algo')!r})"
        )
    name = st.get("network")
    if name not in NETWORKS:
        raise CheckpointError(
            f"checkpoint {ckpt.path}: unknown perception network {name!r} ({list(NETWORKS)})"
        )
    cfg_cls, builder = NETWORKS[name]
    config = st.get("config")
    if not isinstance(config, dict):
        raise CheckpointError(f"checkpoint {ckpt.path}: state.json has no config mapping")
    try:
        model = builder(load_dataclass(cfg_cls, config, name))
    except ConfigError as exc:
        raise CheckpointError(f"checkpoint {ckpt.path}: {exc}") from None
    try:
        model.load_state_dict(ckpt.model, strict=True)
    except RuntimeError as exc:
        msg = f"checkpoint {ckpt.path}: weights do not match {name}: {exc}"
        raise CheckpointError(msg) from None
    return model.eval()
