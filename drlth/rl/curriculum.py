"""The paper's two-stage curriculum (Sec. IV-A): conventional scenarios, then crowded ones.

Promotion rule (*decision*, the paper gives none): leave stage k for k + 1 when

* at least ``min_steps`` env steps were spent in stage k, and
* with ``promote_on: validation`` (default), the deterministic policy's success rate on the
  last validation of stage k (:mod:`drlth.rl.validation`, run by the trainer when
  :meth:`Curriculum.needs_validation`) is at least ``promote_sr``; with
  ``promote_on: rolling``, the success rate over the last ``window`` episodes finished in
  stage k (the window must be full),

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
        self.stage = cfg.start_stage
        self.stage_steps = 0
        self.recent: deque[bool] = deque(maxlen=cfg.window)
        self.val_sr: float | None = None  # last validation SR of this stage
        self.since_val = 0  # updates since that validation (counted once min_steps are met)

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
        """Count ``steps`` env steps (one update) and the outcomes of this stage's episodes
        finished in them."""
        self.stage_steps += steps
        self.recent.extend(bool(s) for s in successes)
        if self.stage_steps >= self.cfg.min_steps:
            self.since_val += 1

    def needs_validation(self) -> bool:
        """Whether the trainer should run a validation now (``promote_on: validation``, not
        the last stage, ``min_steps`` met, none in the last ``validation_every`` updates)."""
        c = self.cfg
        if c.promote_on != "validation" or self.is_last or self.stage_steps < c.min_steps:
            return False
        return self.val_sr is None or self.since_val >= c.validation_every

    def record_validation(self, success_rate: float) -> None:
        """The deterministic success rate of a validation run now."""
        self.val_sr = float(success_rate)
        self.since_val = 0

    def should_promote(self) -> bool:
        """Whether the promotion rule (module docstring) holds now."""
        if self.is_last:
            return False
        c = self.cfg
        if c.max_steps is not None and self.stage_steps >= c.max_steps:
            return True
        if self.stage_steps < c.min_steps:
            return False
        if c.promote_on == "validation":
            return self.val_sr is not None and self.val_sr >= c.promote_sr
        return len(self.recent) == c.window and self.rolling_sr() >= c.promote_sr

    def promote(self) -> None:
        """Move to the next stage and restart its counters."""
        self.stage += 1
        self.stage_steps = 0
        self.recent.clear()
        self.val_sr = None
        self.since_val = 0

    def state_dict(self) -> dict[str, Any]:
        """JSON-able state."""
        return {
            "stage": self.stage,
            "stage_steps": self.stage_steps,
            "recent": list(self.recent),
            "val_sr": self.val_sr,
            "since_val": self.since_val,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.stage = int(state["stage"])
        self.stage_steps = int(state["stage_steps"])
        self.recent = deque((bool(x) for x in state["recent"]), maxlen=self.cfg.window)
        val = state.get("val_sr")
        self.val_sr = None if val is None else float(val)
        self.since_val = int(state.get("since_val", 0))
