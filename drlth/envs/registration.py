"""Registered environment ids.

- ``DRLTH/<Town>-Task<1|2>-v0``: Table I's tasks on Town01, 02, 03, 07 (CARLA-like
  sidewalk walkers, ``scenario.crowd: sidewalk``).
- ``DRLTH/<Town>-Task2Crowded-v0``: Task 2 with the first build's crowd on the road
  (``scenario.crowd: road``), a harder benchmark beyond the paper.
- ``DRLTH/Town02-Stage<1|2>-v0``: the two curriculum stages (conventional, crowded).
- ``DRLTH/Density-<rho>-v0``: the density sweep, rho in 0.0, 0.1, ..., 0.5.

Each id carries a base configuration mapping; keyword arguments of
``gymnasium.make`` / :func:`make_vec` update it (see
:func:`drlth.envs.core.make_config`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from drlth.config import to_dict
from drlth.errors import ConfigError
from drlth.sim.scenario import (
    DENSITY_LEVELS,
    TOWNS,
    curriculum_stage,
    density_scenario,
    task_scenario,
)

ENV_IDS: dict[str, dict[str, Any]] = {}


def _register(env_id: str, scenario) -> None:
    base = {"scenario": to_dict(scenario)}
    ENV_IDS[env_id] = base
    if env_id in gym.registry:
        return
    gym.register(
        id=env_id,
        entry_point="drlth.envs.env:DRLTHEnv",
        vector_entry_point="drlth.envs.vector:DRLTHVectorEnv",
        kwargs={"config": base},
        disable_env_checker=True,
    )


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


def base_config(env_id: str) -> dict[str, Any]:
    """The base configuration mapping of a registered id.

    :raises ConfigError: for an unknown id (the message lists the known ones).
    """
    try:
        return ENV_IDS[env_id]
    except KeyError:
        raise ConfigError(
            f"unknown environment id {env_id!r}; known ids: {', '.join(sorted(ENV_IDS))}"
        ) from None
