"""The paper's two-stage curriculum (Sec. IV-A): conventional scenarios, then crowded ones.

Promotion rule (*decision*, the paper gives none): leave stage k for k + 1 when

* at least ``min_steps`` env steps were spent in stage k, and
* the success rate over the last ``window`` episodes finished in stage k is
  at least ``promote_sr`` (the window must be full),

or, when ``max_steps`` is set, once stage k has used ``max_steps`` env steps.
Stages change only between rollouts; the environments are then re-created.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from drlth.rl.config import CurriculumConfig


class Curriculum:
    """Tracks the stage, the steps spent in it and its rolling success rate."""

    def __init__(self, cfg: CurriculumConfig) -> None:
        self.cfg = cfg
        self.stage = 0
        self.stage_steps = 0
        self.recent: deque[bool] = deque(maxlen=cfg.window)

    @property
    def env_id(self) -> str:
        """Env id of the current stage."""
        return self.cfg.stages[self.stage]

    @property
    def is_last(self) -> bool:
        """True in the last stage."""
        return self.stage == len(self.cfg.stages) - 1

    def rolling_sr(self) -> float:
        """Success rate over the recent episodes of this stage (NaN when none)."""
        return sum(self.recent) / len(self.recent) if self.recent else float("nan")

    def record(self, successes: list[bool], steps: int) -> None:
        """Count ``steps`` env steps and the outcomes of episodes finished in them."""
        self.stage_steps += steps
        self.recent.extend(bool(s) for s in successes)

    def should_promote(self) -> bool:
        """Whether the promotion rule (module docstring) holds now."""
        if self.is_last:
            return False
        c = self.cfg
        if c.max_steps is not None and self.stage_steps >= c.max_steps:
            return True
        full = len(self.recent) == c.window
        return self.stage_steps >= c.min_steps and full and self.rolling_sr() >= c.promote_sr

    def promote(self) -> None:
        """Move to the next stage and restart its counters."""
        self.stage += 1
        self.stage_steps = 0
        self.recent.clear()

    def state_dict(self) -> dict[str, Any]:
        """JSON-able state."""
        return {"stage": self.stage, "stage_steps": self.stage_steps, "recent": list(self.recent)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.stage = int(state["stage"])
        self.stage_steps = int(state["stage_steps"])
        self.recent = deque((bool(x) for x in state["recent"]), maxlen=self.cfg.window)
