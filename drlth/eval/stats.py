"""Interval estimates for evaluation summaries.

* :func:`wilson_interval`: the Wilson score interval of a binomial rate (SR,
  collision and timeout rates). Unlike the normal ("Wald") interval it stays
  inside [0, 1] and is sensible for 0/20 or 20/20.
* :func:`bootstrap_mean_ci`: percentile bootstrap interval of a mean (AT, ALV,
  AAV, PS), seeded so that a report is reproducible.
"""

from __future__ import annotations

import math

import numpy as np

#: Two-sided standard normal quantile of a 95 % interval.
Z95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    r"""Wilson score interval of a binomial proportion.

    .. math::
        \frac{\hat p + \frac{z^2}{2n} \pm z \sqrt{\frac{\hat p (1 - \hat p)}{n}
        + \frac{z^2}{4 n^2}}}{1 + \frac{z^2}{n}}

    :param successes: number of successes k (0 <= k <= n).
    :param trials: number of trials n; with n == 0 the interval is (nan, nan).
    :param z: normal quantile (1.96 for 95 %).
    :returns: (low, high), clipped to [0, 1].
    """
    if trials < 0 or successes < 0 or successes > trials:
        raise ValueError(f"invalid binomial counts: {successes} of {trials}")
    if trials == 0:
        return (math.nan, math.nan)
    n = float(trials)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return (low, high)


def bootstrap_mean_ci(
    values, seed: int = 0, n_resamples: int = 2000, level: float = 0.95
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``values``.

    NaN values are dropped first. With no value the interval is (nan, nan);
    with one value it is degenerate (that value twice).

    :param values: 1-D sequence of numbers.
    :param seed: seed of the resampling generator (same seed -> same interval).
    :param n_resamples: number of bootstrap resamples.
    :param level: coverage, e.g. 0.95.
    """
    x = np.asarray(values, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        return (math.nan, math.nan)
    if x.size == 1:
        return (float(x[0]), float(x[0]))
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(n_resamples, x.size))  # [R, n]
    means = x[idx].mean(axis=1)
    tail = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [tail, 1.0 - tail])
    return (float(lo), float(hi))


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar test of paired successes (the binomial test of the
    discordant pairs).

    :param b: pairs where the first method succeeded and the second failed.
    :param c: pairs where the first failed and the second succeeded.
    :returns: p-value, ``min(1, 2 P[X <= min(b, c)])`` for X ~ Binomial(b + c, 1/2); 1 with
        no discordant pair.
    """
    if b < 0 or c < 0:
        raise ValueError(f"invalid discordant counts: {b}, {c}")
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    # P[X <= k] exactly, in log space so that n of thousands stays finite
    logs = [
        math.lgamma(n + 1) - math.lgamma(i + 1) - math.lgamma(n - i + 1) - n * math.log(2.0)
        for i in range(k + 1)
    ]
    m = max(logs)
    tail = math.exp(m) * sum(math.exp(v - m) for v in logs)
    return min(1.0, 2.0 * tail)
