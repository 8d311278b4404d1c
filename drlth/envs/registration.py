"""Registered environment ids.

- ``DRLTH/<Town>-Task<1|2>-v0``: Table I's tasks on Town01, 02, 03, 07 (CARLA-like
  sidewalk walkers, ``scenario.crowd: sidewalk``), and the scaled tasks of any other
  town in :func:`drlth.maps.list_towns` (an imported map, e.g. ``DRLTH/MyTown-Task1-v0``;
  :func:`drlth.sim.towns.town_task_scenario`).
- ``DRLTH/<Town>-Task2Crowded-v0``: Task 2 with the first build's crowd on the road
  (``scenario.crowd: road``), a harder benchmark beyond the paper; for imported towns
  too.
- ``DRLTH/Town02-Stage<1|2>-v0``: the two curriculum stages (conventional, crowded).
- ``DRLTH/Density-<rho>-v0``: the density sweep, rho in 0.0, 0.1, ..., 0.5.
- ``DRLTH/Toy-v0``: :class:`drlth.envs.toy.ToyScene`, a kinematic stand-in without the
  simulator (tests, examples); its keyword arguments are ``ToySceneConfig`` fields.

Each id carries a base configuration mapping; keyword arguments of
``gymnasium.make`` / :func:`make_vec` update it (see
:func:`drlth.envs.core.make_config`).

The ids of the packaged towns are registered on import. Those of other towns
are resolved when first asked for (:func:`base_config`, so by
``drlth.envs.make`` and ``make_vec``), since the user's map directory may
change; before a plain ``gymnasium.make`` of such an id call
:func:`register_town`.
"""

from __future__ import annotations

import re
from typing import Any

import gymnasium as gym

from drlth.config import to_dict
from drlth.errors import ConfigError
from drlth.sim.scenario import (
    DENSITY_LEVELS,
    TOWNS,
    ScenarioConfig,
    curriculum_stage,
    density_scenario,
    task_scenario,
)

#: Gymnasium id of the toy scene (:mod:`drlth.envs.toy`, registered with the others).
TOY_ENV_ID = "DRLTH/Toy-v0"

#: The ids registered on import (packaged towns) -> base configuration mapping.
ENV_IDS: dict[str, dict[str, Any]] = {}

_TASK_ID = re.compile(r"^DRLTH/(?P<town>.+)-Task(?P<task>[0-9]+)(?P<crowded>Crowded)?-v0$")


def _gym_register(env_id: str, base: dict[str, Any]) -> None:
    """The gymnasium spec of ``env_id`` with the base configuration ``base``."""
    gym.register(
        id=env_id,
        entry_point="drlth.envs.env:DRLTHEnv",
        vector_entry_point="drlth.envs.vector:DRLTHVectorEnv",
        kwargs={"config": base},
        disable_env_checker=True,
    )


def _register(env_id: str, scenario) -> None:
    base = {"scenario": to_dict(scenario)}
    ENV_IDS[env_id] = base
    if env_id in gym.registry:
        return
    _gym_register(env_id, base)


def register_all() -> None:
    """Register every id (idempotent)."""
    for town in TOWNS:
        for task in (1, 2):
            _register(f"DRLTH/{town}-Task{task}-v0", task_scenario(town, task))
        _register(f"DRLTH/{town}-Task2Crowded-v0", task_scenario(town, 2, crowd="road"))
    for stage in (1, 2):
        _register(f"DRLTH/Town02-Stage{stage}-v0", curriculum_stage(stage))
    for rho in DENSITY_LEVELS:
        _register(f"DRLTH/Density-{rho:.1f}-v0", density_scenario(rho))
    if TOY_ENV_ID not in gym.registry:
        gym.register(id=TOY_ENV_ID, entry_point="drlth.envs.toy:ToyScene", disable_env_checker=True)


def _register_lazy(env_id: str, base: dict[str, Any]) -> None:
    """Register (or refresh) the gymnasium spec of a town resolved on demand."""
    spec = gym.registry.get(env_id)
    if spec is not None:
        if spec.kwargs.get("config") == base:
            return
        del gym.registry[env_id]  # the map changed since (re-imported, other map directory)
    _gym_register(env_id, base)


def base_config(env_id: str) -> dict[str, Any]:
    """The base configuration mapping of an id (resolving ``DRLTH/<Town>-Task<k>-v0`` of
    any available town, module docstring).

    :raises ConfigError: for an unknown id (the message lists the known ones).
    """
    hit = ENV_IDS.get(env_id)
    if hit is not None:
        return hit
    m = _TASK_ID.match(env_id)
    if m is not None:
        from drlth.maps import list_towns

        available = list_towns()
        if m["town"] in available:
            extra = {"crowd": "road"} if m["crowded"] else {}
            base = {"scenario": to_dict(task_scenario(m["town"], int(m["task"]), **extra))}
            _register_lazy(env_id, base)
            return base
        raise ConfigError(
            f"unknown environment id {env_id!r}: no town {m['town']!r}; available towns: "
            f"{', '.join(available)} (`drlth maps import` adds one)"
        )
    raise ConfigError(
        f"unknown environment id {env_id!r}; known ids: {', '.join(sorted(ENV_IDS))}, "
        "and DRLTH/<Town>-Task<1|2>-v0 for any town of `drlth maps list`"
    )


def register_town(town: str) -> tuple[str, str]:
    """Register Task 1 and Task 2 of ``town`` with gymnasium; returns their ids.

    :raises ConfigError: when ``town`` is not available.
    """
    ids = (f"DRLTH/{town}-Task1-v0", f"DRLTH/{town}-Task2-v0")
    for env_id in ids:
        base_config(env_id)
    return ids


def env_scenario(env_id: str, overrides: dict[str, Any] | None = None) -> ScenarioConfig:
    """The scenario ``env_id`` runs with ``overrides`` (strictly checked), after checking
    that its routes fit on the town (:func:`drlth.sim.towns.check_route_fits`).

    :raises ConfigError: unknown id, bad override.
    :raises SpawnError: the town's lane graph cannot host the routes.
    """
    from drlth.config import load_dataclass
    from drlth.maps import load_town
    from drlth.sim.towns import apply_scenario_overrides, check_route_fits

    sc = load_dataclass(ScenarioConfig, base_config(env_id)["scenario"], "scenario")
    sc = apply_scenario_overrides(sc, overrides or {})
    check_route_fits(load_town(sc.town), sc)
    return sc
