"""Read (and write) a policy network from a checkpoint directory: safetensors + JSON, no pickles.

Two layouts are understood (DESIGN.md section 6):

- the PPO trainer's (the format of :mod:`drlth.checkpoint`): ``DIR/state.json`` with the model
  config at ``config.model`` and ``DIR/model.safetensors``; read through ``drlth.checkpoint``
  so the digests are checked. A run directory (with ``latest`` or ``checkpoints/``) resolves to its
  newest checkpoint.
- a network-only one written by :func:`save_model`: ``DIR/config.json`` holding the model
  config under ``"model"`` (or as the whole file) and ``DIR/model.safetensors`` (or the only
  ``*.safetensors`` file), keys optionally prefixed ``"model."``.

Configs written before a field existed lack it; :func:`legacy_model_mapping` fills such
fields with the value the old code had, told by the weights (``alpha_mode: scalar`` for a
GHAM with the global ``alpha_logit``, e.g. ``checkpoints/drlth-town02``).
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from torch import nn

from drlth.checkpoint import find_latest, load_checkpoint
from drlth.config import load_dataclass, to_dict
from drlth.errors import CheckpointError, ConfigError
from drlth.models.config import ModelConfig
from drlth.models.registry import build_model


def save_model(model: nn.Module, directory: str | Path) -> Path:
    """Write ``model`` (with a ``cfg`` attribute) as ``config.json`` + ``model.safetensors``."""
    from safetensors.torch import save_file

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    (d / "config.json").write_text(json.dumps({"model": to_dict(model.cfg)}, indent=2))
    state = {k: v.detach().contiguous().cpu() for k, v in model.state_dict().items()}
    save_file(state, str(d / "model.safetensors"))
    return d


def legacy_model_mapping(mapping: dict, state_keys) -> dict:
    """``mapping`` with the fields an old checkpoint's config lacks, inferred from its weights.

    :param state_keys: the checkpoint's weight names.
    """
    out = dict(mapping)
    if "alpha_mode" not in out and any(str(k).endswith("fusion.alpha_logit") for k in state_keys):
        out["alpha_mode"] = "scalar"  # written before input-conditioned alphas existed
    return out


def _weights_file(d: Path) -> Path:
    p = d / "model.safetensors"
    if p.is_file():
        return p
    found = sorted(d.glob("*.safetensors"))
    if len(found) != 1:
        raise CheckpointError(
            f"checkpoint {d}: expected model.safetensors or exactly one *.safetensors file, "
            f"found {[f.name for f in found]}"
        )
    return found[0]


def load_model(directory: str | Path, map_location: str = "cpu") -> nn.Module:
    """Build the network described by a checkpoint directory and load its weights.

    :raises CheckpointError: missing files, malformed JSON, mismatched or non-finite tensors.
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    d = Path(directory)
    if not (d / "config.json").is_file() and (
        (d / "state.json").is_file() or (d / "latest").is_file() or (d / "checkpoints").is_dir()
    ):
        return _load_trainer_checkpoint(d)
    cfg_path = d / "config.json"
    if not cfg_path.is_file():
        raise CheckpointError(f"checkpoint {d}: no config.json or state.json")
    try:
        raw = json.loads(cfg_path.read_text())
    except json.JSONDecodeError as exc:
        raise CheckpointError(f"checkpoint {cfg_path}: invalid JSON ({exc})") from None
    mapping = raw.get("model", raw) if isinstance(raw, dict) else None
    if not isinstance(mapping, dict):
        raise CheckpointError(f"checkpoint {cfg_path}: no model config mapping")
    try:
        state = load_file(str(_weights_file(d)), device=map_location)
    except (SafetensorError, OSError) as exc:
        raise CheckpointError(f"checkpoint {d}: cannot read weights ({exc})") from None
    try:
        cfg = load_dataclass(ModelConfig, legacy_model_mapping(mapping, state), "model")
        model = build_model(cfg)
    except ConfigError as exc:
        raise CheckpointError(f"checkpoint {cfg_path}: {exc}") from None
    return _finish(model, cfg, state, d)


def _load_trainer_checkpoint(d: Path) -> nn.Module:
    """A checkpoint (or run directory) written by the PPO trainer."""
    if not (d / "state.json").is_file():
        d = find_latest(d)
    ckpt = load_checkpoint(d)
    mapping = ckpt.state.get("config", {}).get("model")
    if not isinstance(mapping, dict):
        raise CheckpointError(f"checkpoint {d}: state.json has no config.model mapping")
    try:
        cfg = load_dataclass(ModelConfig, legacy_model_mapping(mapping, ckpt.model), "model")
        model = build_model(cfg)
    except ConfigError as exc:
        raise CheckpointError(f"checkpoint {d}: {exc}") from None
    return _finish(model, cfg, dict(ckpt.model), d)


def _finish(model: nn.Module, cfg: ModelConfig, state: dict, d: Path) -> nn.Module:
    if any(k.startswith("model.") for k in state):
        state = {k[6:]: v for k, v in state.items() if k.startswith("model.")}
    for k, v in state.items():
        if v.is_floating_point() and not torch.isfinite(v).all():
            raise CheckpointError(f"checkpoint {d}: tensor {k} holds non-finite values")
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise CheckpointError(f"checkpoint {d}: weights do not match {cfg.name}: {exc}") from None
    return model.eval()
