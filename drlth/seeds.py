"""The seed ranges of training, validation and evaluation, disjoint by construction.

* training: ``[0, TRAIN_SEED_LIMIT)``, ``TRAIN_SEED_LIMIT = EVAL_SEED_BASE - VALIDATION_SEEDS``;
* validation (planner tuning, the trainers' validations): ``[TRAIN_SEED_LIMIT,
  EVAL_SEED_BASE)``, :func:`tuning_seeds`;
* evaluation: ``[EVAL_SEED_BASE, ...)``, :func:`eval_seeds`.

The evaluation protocol (:mod:`drlth.eval.runner`) and the trainers (:mod:`drlth.rl`) both
read them here.
"""

from __future__ import annotations

from drlth.errors import ConfigError

#: First evaluation seed; training seeds stay below it.
EVAL_SEED_BASE = 1_000_000
#: Size of the validation seed range just below :data:`EVAL_SEED_BASE`.
VALIDATION_SEEDS = 10_000
#: Training reset seeds stay below the validation range (990,000-999,999).
TRAIN_SEED_LIMIT = EVAL_SEED_BASE - VALIDATION_SEEDS


def eval_seeds(episodes: int, seed_offset: int = 0) -> list[int]:
    """Seeds of ``episodes`` evaluation episodes starting at ``seed_offset``."""
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}")
    if seed_offset < 0:
        raise ConfigError(f"--seed-offset must be >= 0, got {seed_offset}")
    return [EVAL_SEED_BASE + seed_offset + i for i in range(episodes)]


def tuning_seeds(episodes: int, seed_offset: int = 0) -> list[int]:
    """Seeds of ``episodes`` tuning episodes: the validation range, from its start."""
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}")
    if seed_offset < 0 or seed_offset + episodes > VALIDATION_SEEDS:
        raise ConfigError(
            f"tuning seeds must stay in the validation range: offset + episodes <= "
            f"{VALIDATION_SEEDS}, got {seed_offset} + {episodes}"
        )
    return [TRAIN_SEED_LIMIT + seed_offset + i for i in range(episodes)]


#: Seed split name -> seeds function (``drlth eval --split``).
SPLITS = {"eval": eval_seeds, "tuning": tuning_seeds}
