"""Checks that stop a run cleanly when numbers go bad."""

from __future__ import annotations

import numpy as np

from drlth.errors import DrlthError, SensorDataError


class TrainingError(DrlthError, RuntimeError):
    """Training cannot go on (a non-finite loss, gradient or reward)."""


def check_finite_obs(obs: dict[str, np.ndarray]) -> None:
    """Raise :class:`SensorDataError` naming the key if a float observation is NaN/Inf."""
    for key, value in obs.items():
        arr = np.asarray(value)
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            bad = int(np.count_nonzero(~np.isfinite(arr)))
            raise SensorDataError(
                f"observation '{key}' holds {bad} non-finite value(s); stopping the run "
                "without writing a checkpoint"
            )
