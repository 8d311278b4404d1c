"""Classical planners behind the evaluation policy protocol (ARCHITECTURE.md "Policies").

``PLANNERS`` maps a name (``drlth eval --policy NAME``) to a class; each class
takes an optional config dataclass and exposes ``name``, ``obs_keys``,
``reset(seed)`` and ``act(obs) -> (2,) float32``. They read observation keys
only, never simulator internals.
"""

from __future__ import annotations

from drlth.planners.dwa import DWAConfig, DWAPlanner
from drlth.planners.orca import ORCAConfig, ORCAPlanner
from drlth.planners.route import RouteConfig, RouteFollower

#: Registry of classical planners by name.
PLANNERS: dict[str, type] = {"dwa": DWAPlanner, "orca": ORCAPlanner, "route": RouteFollower}


def make_planner(name: str, **config):
    """Build planner ``name`` with config overrides (strictly checked)."""
    from drlth.config import load_dataclass
    from drlth.errors import ConfigError

    if name not in PLANNERS:
        raise ConfigError(f"unknown planner {name!r}; available: {', '.join(sorted(PLANNERS))}")
    cls = PLANNERS[name]
    cfg_cls = {"dwa": DWAConfig, "orca": ORCAConfig, "route": RouteConfig}[name]
    return cls(load_dataclass(cfg_cls, config, where=name))


__all__ = [
    "PLANNERS",
    "DWAConfig",
    "DWAPlanner",
    "ORCAConfig",
    "ORCAPlanner",
    "RouteConfig",
    "RouteFollower",
    "make_planner",
]
