"""Registry of policy networks: ``MODELS[name] -> class(cfg)``; baselines register here too."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from torch import nn

from drlth.config import load_dataclass
from drlth.errors import ConfigError
from drlth.models.config import ModelConfig
from drlth.models.network import DRLH, DRLT, DRLTH

#: Name -> model class taking a :class:`ModelConfig`. Extend with :func:`register_model`.
MODELS: dict[str, type[nn.Module]] = {"drlth": DRLTH, "drl-t": DRLT, "drl-h": DRLH}


def register_model(name: str) -> Callable[[type[nn.Module]], type[nn.Module]]:
    """Class decorator adding a model class to :data:`MODELS` under ``name``."""

    def deco(cls: type[nn.Module]) -> type[nn.Module]:
        if name in MODELS and MODELS[name] is not cls:
            raise ConfigError(f"model name {name!r} is already registered to {MODELS[name]}")
        MODELS[name] = cls
        return cls

    return deco


def build_model(cfg: ModelConfig | Mapping[str, Any] | str) -> nn.Module:
    """Instantiate the registered model for ``cfg`` (a config, a mapping or just a name).

    :raises ConfigError: on an unknown model name or invalid config keys.
    """
    if isinstance(cfg, str):
        cfg = ModelConfig(name=cfg)
    elif not isinstance(cfg, ModelConfig):
        cfg = load_dataclass(ModelConfig, dict(cfg), "model")
    if cfg.name not in MODELS:
        raise ConfigError(f"unknown model {cfg.name!r}; registered: {', '.join(sorted(MODELS))}")
    cls = MODELS[cfg.name]
    if cfg.state_std and not getattr(cls, "supports_state_std", False):
        raise ConfigError(f"model.state_std: {cfg.name} has a state-independent log-std only")
    return cls(cfg)
