"""Counter-based uniforms for the perception-error models.

A draw is fixed by (env seed, step, stream, index). The expensive part, the
hash of (seed, step, stream), is done once per stream and step
(:func:`stream_key`); each index then costs one SplitMix64 round
(:func:`draw`), as in SplitMix64's own sequence with state ``key + index *
golden``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drlth.sim.rng import hash4, mix64

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2^-53
_NO_COUNTER = np.int64(0)  # hash4's last counter (an int64: no literal specialisation)


@njit(cache=True)
def stream_key(seed: np.uint64, step: np.int64, stream: np.int64) -> np.uint64:
    """Key of one random stream of one environment at one step."""
    return hash4(seed, step, stream, _NO_COUNTER)


@njit(cache=True)
def draw(key: np.uint64, index: np.int64) -> float:
    """Uniform in [0, 1) for ``index`` (>= 0) of the stream ``key``."""
    return float(mix64(key + np.uint64(index) * _GOLDEN) >> _S11) * _INV53
