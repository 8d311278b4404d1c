"""Several VectorEnvs stepped as one: the curriculum keeps some Task 1 envs in stage 2.

``MixedVecEnv([a, b])`` has ``a.num_envs + b.num_envs`` envs, ``a``'s first. Observations,
rewards, terminations and infos are concatenated along the env axis; an info key that only
some parts give this step (``final_obs`` when only one part had an episode end) is filled for
the others with ``False`` (masks), ``None`` (object arrays) or zeros, which the ``_final_*``
masks leave unread. ``reset(seed=s)`` resets part ``i`` with ``s + offset_i``, so env ``j``
of the whole gets seed ``s + j`` as in a single VectorEnv.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["MixedVecEnv"]


def _filler(template: Any, n: int) -> Any:
    if isinstance(template, dict):
        return {k: _filler(v, n) for k, v in template.items()}
    t = np.asarray(template)
    if t.dtype == object:
        return np.full((n, *t.shape[1:]), None, dtype=object)
    return np.zeros((n, *t.shape[1:]), dtype=t.dtype)


def _is_batched(v: Any, n: int) -> bool:
    if isinstance(v, dict):
        return all(_is_batched(x, n) for x in v.values())
    return isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == n


def _concat(pieces: list[Any]) -> Any:
    if isinstance(pieces[0], dict):
        return {k: _concat([p[k] for p in pieces]) for k in pieces[0]}
    return np.concatenate(pieces, axis=0)


def merge_infos(infos: list[dict[str, Any]], sizes: list[int]) -> dict[str, Any]:
    """Concatenate the per-env arrays of several VectorEnvs' infos (module docstring)."""
    out: dict[str, Any] = {}
    keys: list[str] = []
    for info in infos:
        keys += [k for k in info if k not in keys]
    for k in keys:
        batched = [
            info[k] for info, n in zip(infos, sizes) if k in info and _is_batched(info[k], n)
        ]
        if not batched:  # not a per-env array: keep the first part's value
            out[k] = next(info[k] for info in infos if k in info)
            continue
        template = batched[0]
        pieces = []
        for info, n in zip(infos, sizes):
            v = info.get(k)
            pieces.append(v if v is not None and _is_batched(v, n) else _filler(template, n))
        out[k] = _concat(pieces)
    return out


class MixedVecEnv:
    """VectorEnvs ``parts`` stepped together as one (module docstring)."""

    def __init__(self, parts: list[Any]) -> None:
        if not parts:
            raise ValueError("MixedVecEnv needs at least one part")
        self.parts = list(parts)
        self.sizes = [int(p.num_envs) for p in self.parts]
        self.offsets = np.cumsum([0, *self.sizes[:-1]]).tolist()
        self.num_envs = int(sum(self.sizes))
        for attr in ("single_action_space", "single_observation_space"):
            if hasattr(self.parts[0], attr):
                setattr(self, attr, getattr(self.parts[0], attr))

    def reset(self, seed: int | None = None, **kwargs):
        """Reset every part (part i with ``seed + offset_i``)."""
        results = [
            p.reset(seed=None if seed is None else int(seed) + off, **kwargs)
            for p, off in zip(self.parts, self.offsets)
        ]
        obs = _concat([r[0] for r in results])
        return obs, merge_infos([r[1] for r in results], self.sizes)

    def step(self, actions: np.ndarray):
        """Step every part with its rows of ``actions`` [E, 2]."""
        actions = np.asarray(actions)
        results = [
            p.step(actions[off : off + n])
            for p, off, n in zip(self.parts, self.offsets, self.sizes)
        ]
        obs = _concat([r[0] for r in results])
        reward = np.concatenate([np.asarray(r[1]) for r in results])
        term = np.concatenate([np.asarray(r[2], bool) for r in results])
        trunc = np.concatenate([np.asarray(r[3], bool) for r in results])
        return obs, reward, term, trunc, merge_infos([r[4] for r in results], self.sizes)

    def __getattr__(self, name: str):
        # get_state / set_state only when every part has them (the trainer checks hasattr)
        if name in ("get_state", "set_state") and all(
            hasattr(p, name) for p in self.__dict__.get("parts", [])
        ):
            return getattr(self, f"_{name}")
        raise AttributeError(name)

    def _get_state(self) -> dict[str, Any]:
        return {f"part{i}": p.get_state() for i, p in enumerate(self.parts)}

    def _set_state(self, state: dict[str, Any]) -> None:
        for i, p in enumerate(self.parts):
            p.set_state(state[f"part{i}"])

    def close(self) -> None:
        """Close every part."""
        for p in self.parts:
            p.close()
