r"""Return normalisation for the learner ("reward scaling", as SB3's ``VecNormalize(norm_reward)``).

Each environment keeps the discounted return of its current episode,
:math:`G_t = \gamma G_{t-1} + r_t` (reset to 0 after the episode ends), and a running
variance :math:`\sigma^2` of all :math:`G_t` seen so far is kept (Chan et al.'s parallel
update, exact from the first sample on). The learner sees :math:`r_t / \sqrt{\sigma^2 + \epsilon}`;
nothing is subtracted (a shifted reward would change the optimal policy where episodes end
early). *Decision*: one divisor per rollout, the one after the rollout's returns were merged
(SB3 divides each step by the statistics up to that step): the first steps of a run would
otherwise be divided by the std of a handful of one-step returns (tens of times too small),
and within a rollout value targets and advantages are then exactly the true ones over a
constant. Episode
returns, logs and evaluation keep the environment's own reward: only the value targets and
advantages of PPO are in scaled units (Engstrom et al. 2020, "Implementation matters in deep
policy gradients", and Huang et al. 2022, "The 37 implementation details of PPO").

Unlike SB3 there is no clip of the scaled reward: with Eq. 2-10 the largest single reward
(R_c = -10) is a small multiple of the return's std.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ReturnNormalizer", "RunningMeanStd"]


class RunningMeanStd:
    """Running mean and (population) variance of scalars, merged batch by batch (exact)."""

    def __init__(self) -> None:
        self.mean = 0.0
        self.var = 0.0
        self.count = 0

    def update(self, x: np.ndarray) -> None:
        """Merge the samples ``x`` [N]."""
        x = np.asarray(x, np.float64).ravel()
        n = x.size
        if n == 0:
            return
        b_mean, b_var = float(x.mean()), float(x.var())
        tot = self.count + n
        delta = b_mean - self.mean
        m2 = self.var * self.count + b_var * n + delta * delta * self.count * n / tot
        self.mean += delta * n / tot
        self.var = m2 / tot
        self.count = tot


class ReturnNormalizer:
    """Scales rewards by the running std of the discounted return (module docstring).

    :param num_envs: E.
    :param gamma: discount of the return (PPO's gamma).
    :param epsilon: added to the variance before the square root.
    """

    def __init__(self, num_envs: int, gamma: float, epsilon: float = 1e-8) -> None:
        self.gamma = float(gamma)
        self.epsilon = float(epsilon)
        self.ret = np.zeros(num_envs, np.float64)  # discounted return of the current episode
        self.rms = RunningMeanStd()

    @property
    def scale(self) -> float:
        """The current divisor sqrt(var + epsilon) (1 before any sample)."""
        return float(np.sqrt(self.rms.var + self.epsilon)) if self.rms.count else 1.0

    def observe(self, reward: np.ndarray, done: np.ndarray) -> None:
        """Merge the discounted returns after one step's rewards [E].

        :param done: bool [E], the episode ended with this step (the return restarts).
        """
        self.ret = self.ret * self.gamma + np.asarray(reward, np.float64)
        self.rms.update(self.ret)
        self.ret[np.asarray(done, bool)] = 0.0

    def state_dict(self) -> tuple[dict, np.ndarray]:
        """(JSON-able statistics, the per-env returns [E]) for a checkpoint."""
        return {"mean": self.rms.mean, "var": self.rms.var, "count": self.rms.count}, self.ret

    def load_state_dict(self, stats: dict, ret: np.ndarray) -> None:
        """Restore :meth:`state_dict`."""
        self.rms.mean = float(stats["mean"])
        self.rms.var = float(stats["var"])
        self.rms.count = int(stats["count"])
        self.ret = np.asarray(ret, np.float64).copy()
