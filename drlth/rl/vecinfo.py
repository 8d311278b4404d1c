"""Reading a VectorEnv's ``info`` with same-step autoreset.

Gymnasium vector envs give ``info["final_obs"]`` / ``info["final_info"]`` either
as dicts of arrays over environments (with a ``"_final_obs"`` mask) or as
object arrays of per-env dicts. These helpers accept both.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Reward terms of Eq. 2-10, in the order they are logged.
REWARD_TERMS = ("r_d1", "r_d2", "r_time", "r_c", "r_b", "r_v", "r_w", "r_u")


def final_obs_rows(info: dict[str, Any], rows: np.ndarray) -> dict[str, np.ndarray]:
    """The final observations of the environments ``rows``: dict of [R, ...] arrays."""
    fo = info["final_obs"]
    if isinstance(fo, dict):
        return {k: np.asarray(v)[rows] for k, v in fo.items()}
    items = [fo[r] for r in rows]
    return {k: np.stack([np.asarray(it[k]) for it in items]) for k in items[0]}


def final_info_value(info: dict[str, Any], key: str, rows: np.ndarray, default: Any) -> np.ndarray:
    """``final_info[key]`` of the environments ``rows`` (``default`` where missing) [R]."""
    fi = info.get("final_info")
    if fi is None:
        return np.full(len(rows), default)
    if isinstance(fi, dict):
        if key not in fi:
            return np.full(len(rows), default)
        return np.asarray(fi[key])[rows]
    return np.asarray([(fi[r] or {}).get(key, default) for r in rows])


def step_terms(info: dict[str, Any], done: np.ndarray, num_envs: int) -> dict[str, np.ndarray]:
    """Reward terms [E] of the step just taken; ended envs read them from final_info."""
    out = {}
    rows = np.flatnonzero(done)
    for key in REWARD_TERMS:
        if key in info:
            v = np.asarray(info[key], np.float64).copy()
        elif rows.size and "final_info" in info:
            v = np.zeros(num_envs)
        else:
            continue
        if rows.size and "final_info" in info:
            v[rows] = final_info_value(info, key, rows, 0.0).astype(np.float64)
        out[key] = v
    return out
