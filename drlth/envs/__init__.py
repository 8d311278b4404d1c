"""Gymnasium environments of DRL-TH (never imports torch).

``import drlth.envs`` registers the ids listed in
:mod:`drlth.envs.registration`; :func:`make_vec` builds the native VectorEnv.
"""

from __future__ import annotations

from typing import Any

from drlth.envs.registration import ENV_IDS, base_config, register_all, register_town

register_all()


def make(env_id: str, **kwargs: Any):
    """A single :class:`~drlth.envs.env.DRLTHEnv` of an id (clear error if unknown).

    ``DRLTH/<Town>-Task<1|2>-v0`` works for every town of :func:`drlth.maps.list_towns`,
    imported ones included (:mod:`drlth.envs.registration`).
    """
    from drlth.envs.env import DRLTHEnv

    return DRLTHEnv(config=base_config(env_id), **kwargs)


def make_vec(env_id: str, num_envs: int, seed: int | None = None, **kwargs: Any):
    """The native VectorEnv of ``num_envs`` copies of ``env_id``, reset with ``seed`` if given.

    Env i is seeded with ``seed + i``. Keyword arguments override the id's
    configuration (``history``, ``extra_obs``, ``weather``, ``scenario``, ``world``, ``reward``).
    """
    from drlth.envs.vector import DRLTHVectorEnv

    env = DRLTHVectorEnv(num_envs=num_envs, config=base_config(env_id), **kwargs)
    if seed is not None:
        env.reset(seed=seed)
    return env


__all__ = ["ENV_IDS", "make", "make_vec", "register_town"]
