"""Counter-based random numbers for Numba kernels (no global RNG).

``uniform(seed, a, b, c)`` hashes a seed and three counters (for example env,
agent and event count) with SplitMix64, so a kernel draws the same number for
the same (seed, env, agent, event) whatever the order of evaluation or the
number of environments in the batch.
"""

from __future__ import annotations

import bisect

import numpy as np
from numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2^-53


@njit(cache=True)
def mix64(x: np.uint64) -> np.uint64:
    """SplitMix64 finaliser of one 64-bit word."""
    z = x + _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True)
def hash4(seed: np.uint64, a: np.int64, b: np.int64, c: np.int64) -> np.uint64:
    """Hash of a seed and three non-negative counters."""
    h = mix64(seed)
    h = mix64(h ^ np.uint64(a))
    h = mix64(h ^ np.uint64(b))
    return mix64(h ^ np.uint64(c))


@njit(cache=True)
def uniform(seed: np.uint64, a: np.int64, b: np.int64, c: np.int64) -> float:
    """A float in [0, 1) determined by (seed, a, b, c)."""
    return float(hash4(seed, a, b, c) >> _S11) * _INV53


class WeightedDraw:
    """``rng.choice(len(weights), p=weights)`` of a NumPy Generator, bit for bit, but cheaper.

    NumPy's ``choice`` validates ``p`` and builds the normalised cumulative sum on every
    call, then draws one ``rng.random()`` and takes the first cumulative value above it
    (``searchsorted(..., side="right")``). This does the same with the cumulative sum
    built once: the same index and the same generator state after the draw
    (tests/sim/traffic/test_traffic_weighted_draw.py checks it against ``choice``).

    :param weights: non-negative weights summing to 1 (as ``choice`` requires).
    """

    def __init__(self, weights: np.ndarray) -> None:
        cdf = np.asarray(weights, np.float64).cumsum()
        cdf /= cdf[-1]
        self._cdf = cdf.tolist()

    def __call__(self, rng: np.random.Generator) -> int:
        return bisect.bisect_right(self._cdf, rng.random())
