"""Crowd models: batched pedestrian velocity updates for E environments.

Two models share one call signature (see :class:`CrowdModel`)::

    model = CROWD_MODELS["orca"]                    # or "social_force"
    params = load_dataclass(model.params_cls, cfg)  # OrcaParams / SocialForceParams
    obstacles = build_obstacles(static_box)         # once per episode
    new_vel = model.velocities(pos, vel, pref_vel, radius, max_speed, active, params,
                               obstacles=obstacles, ext_pos=..., ext_vel=...,
                               ext_radius=..., ext_active=..., ped_ignore_robot=...)

Arrays: pos/vel/pref_vel [E, M, 2] float32, radius/max_speed [E, M], active [E, M]
bool; external (non-cooperating) agents ext_pos/ext_vel [E, Mx, 2], ext_radius
[E, Mx], ext_active [E, Mx] with index 0 the robot. The caller integrates
positions. Nothing here imports torch.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from drlth.sim.crowd.obstacles import ObstacleSet, box_polygons, build_obstacles, empty_obstacles
from drlth.sim.crowd.orca import OrcaParams, orca_step, orca_velocities
from drlth.sim.crowd.social_force import SocialForceParams, social_force_velocities


@dataclass(frozen=True)
class CrowdModel:
    """A crowd model entry of :data:`CROWD_MODELS`.

    :ivar name: registry name.
    :ivar params_cls: frozen dataclass of its parameters (load with
        :func:`drlth.config.load_dataclass`).
    :ivar velocities: ``f(pos, vel, pref_vel, radius, max_speed, active, params, *,
        obstacles, ext_pos, ext_vel, ext_radius, ext_active, ped_ignore_robot, out)
        -> new velocities [E, M, 2]``.
    """

    name: str
    params_cls: type
    velocities: Callable[..., Any]


CROWD_MODELS: MappingProxyType[str, CrowdModel] = MappingProxyType(
    {
        "orca": CrowdModel("orca", OrcaParams, orca_velocities),
        "social_force": CrowdModel("social_force", SocialForceParams, social_force_velocities),
    }
)
"""Crowd models by config name (read-only)."""


def get_crowd_model(name: str) -> CrowdModel:
    """The registered crowd model ``name``.

    :raises ConfigError: for an unknown name (the message lists the valid ones).
    """
    from drlth.errors import ConfigError

    try:
        return CROWD_MODELS[name]
    except KeyError:
        raise ConfigError(
            f"unknown crowd model {name!r}; choose one of {', '.join(sorted(CROWD_MODELS))}"
        ) from None


__all__ = [
    "CROWD_MODELS",
    "CrowdModel",
    "ObstacleSet",
    "OrcaParams",
    "SocialForceParams",
    "box_polygons",
    "build_obstacles",
    "empty_obstacles",
    "get_crowd_model",
    "orca_step",
    "orca_velocities",
    "social_force_velocities",
]
