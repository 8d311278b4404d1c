r"""The DRL-TH reward, Eq. 2-10 of the paper, vectorised over environments.

.. math::

    R = R_{success} + R_{safety} + R_{smooth}, \quad
    R_{success} = R_{d1} + R_{d2} + R_{time}, \quad
    R_{safety} = R_c + R_b, \quad
    R_{smooth} = R_v + R_w + R_u

- Eq. 3: :math:`R_{d1} = 1 \cdot (d_o - d_n)`, :math:`d_o` the distance to the
  target recorded at the last refresh, :math:`d_n` the current one; set to 0
  when :math:`|R_{d1}| > 0.9`.
- Eq. 4: :math:`R_{d2} = \max(0, 6 - 12 d_g)`, paid once, on the step a target is
  reached, with :math:`d_g` the closest approach to the target point (below).
- Eq. 5: :math:`R_{time} = -0.1` per decision step (a sentence of the paper; the LaTeX source
  gives it no number, so its Eq. 5-9 are our 6-10: docs/DECISIONS.md, "Equation numbers").
- Eq. 6: :math:`R_c = -10` on collision (leaving the road included).
- Eq. 7: :math:`R_b = -0.1` per step while driving against the lane direction.
- Eq. 8: :math:`R_v = 0.1 \max(0, v - 0.5)`.
- Eq. 9: :math:`R_w = -\min(0.5, 0.5 w^2)`.
- Eq. 10: :math:`R_u = -\min(0.3, 0.1 u^2)`, u the linear acceleration [m/s^2].

Decisions where the paper is silent (DESIGN.md section 3):

- The "target point" of Eq. 3-4 is the current subgoal of the route (the
  final goal on the last leg). When the target switches to the next subgoal,
  :math:`d_o` is re-recorded for the new target so no jump leaks into R_d1.
- "Updated every 10 time steps" is kept as a period in seconds, 0.5 s (10
  steps of CARLA's 0.05 s), whatever the control period. The refresh happens
  after the step's reward, so the reward of the k-th step after a refresh is
  the progress made over those k steps.
- **R_d2 (Eq. 4) is paid on reaching a target, with d_g the closest approach**
  (``d2_mode: reach``, DESIGN.md section 8). Read literally, per step with d_g the
  distance, Eq. 4 is positive only within 0.5 m of the target, but a subgoal switches
  at 2.0 m and the final goal ends the episode at 1.5 m (``WorldConfig``), so the term
  was always 0. On the step a subgoal switches or the final goal is reached, d_g is
  the closest approach to the target point of the robot continuing on its heading:
  :math:`d |\sin\beta|` (:math:`\beta` its bearing in the robot frame) when the
  point is ahead, :math:`d` when it is behind (:func:`closest_approach`). Driving
  straight at the point earns 6, a 0.5 m miss 0: still "a continuous reward that
  incentivises approaching" the point, reachable under any reach radius, and paid
  once per target, so it does not reward lingering near it (a per-step ramp would pay
  a slow robot more). ``d2_mode: per_step`` keeps the literal per-step form.
- "Driving against traffic" means the robot's heading differs from the lane
  direction under its centre by more than 90 degrees; junctions and cells with
  no lane direction never count.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from drlth.errors import ConfigError

#: Names of the reward terms, as they appear in ``info`` (``r_<name>``).
TERMS = ("d1", "d2", "time", "c", "b", "v", "w", "u")


@dataclass(frozen=True)
class RewardConfig:
    """Coefficients of Eq. 2-10 (paper values by default)."""

    d1_scale: float = 1.0
    """Eq. 3 scale of the progress term."""
    d1_guard: float = 0.9
    """Eq. 3: R_d1 := 0 when |R_d1| exceeds this [m]."""
    d1_refresh_s: float = 0.5
    """Period of the d_o refresh [s] (10 CARLA steps of 0.05 s)."""
    d2_max: float = 6.0
    """Eq. 4 offset."""
    d2_slope: float = 12.0
    """Eq. 4 slope [1/m]."""
    d2_mode: Literal["reach", "per_step"] = "reach"
    """When Eq. 4 is paid (*decision*, module docstring): ``reach``, once on reaching a
    target with d_g the closest approach; ``per_step``, the literal form (every step,
    d_g the distance), which a 2.0 m / 1.5 m reach radius makes always 0."""
    time: float = -0.1
    """Eq. 5, per decision step."""
    collision: float = -10.0
    """Eq. 6."""
    wrong_way: float = -0.1
    """Eq. 7, per step against the lane direction."""
    v_coef: float = 0.1
    """Eq. 8 coefficient."""
    v_min: float = 0.5
    """Eq. 8 threshold [m/s]."""
    w_coef: float = 0.5
    """Eq. 9 coefficient."""
    w_cap: float = 0.5
    """Eq. 9 cap."""
    u_coef: float = 0.1
    """Eq. 10 coefficient."""
    u_cap: float = 0.3
    """Eq. 10 cap."""

    def __post_init__(self) -> None:
        if self.d1_refresh_s <= 0:
            raise ConfigError("reward.d1_refresh_s must be positive")
        if self.d1_guard <= 0:
            raise ConfigError("reward.d1_guard must be positive")
        if self.d2_mode not in ("reach", "per_step"):
            raise ConfigError(f"reward.d2_mode must be 'reach' or 'per_step', got {self.d2_mode!r}")


def closest_approach(d: np.ndarray, cos_b: np.ndarray, sin_b: np.ndarray) -> np.ndarray:
    """Closest approach [m] to a point at distance ``d`` and bearing b (robot frame) of a robot
    that keeps its heading: ``d |sin b|`` when the point is ahead (cos b > 0), else ``d``.

    Shapes: all [E].
    """
    d = np.asarray(d, np.float64)
    return np.where(np.asarray(cos_b) > 0.0, d * np.abs(np.asarray(sin_b, np.float64)), d)


class RewardTracker:
    """Per-environment state of Eq. 3 (the recorded distance d_o and its refresh clock).

    :param num_envs: number of environments E.
    :param config: reward coefficients.
    :param control_dt: decision period [s].
    """

    def __init__(self, num_envs: int, config: RewardConfig, control_dt: float) -> None:
        self.config = config
        self.control_dt = float(control_dt)
        self.d_o = np.zeros(num_envs, np.float64)  # [m] distance at the last refresh
        self.t_since = np.zeros(num_envs, np.float64)  # [s] since the last refresh

    def reset(self, index: np.ndarray | int, d_now: np.ndarray | float) -> None:
        """Start episodes ``index`` with the current distance to the target."""
        self.d_o[index] = d_now
        self.t_since[index] = 0.0

    def step(
        self,
        d_target: np.ndarray,
        target_switched: np.ndarray,
        d_target_new: np.ndarray,
        collided: np.ndarray,
        wrong_way: np.ndarray,
        v: np.ndarray,
        w: np.ndarray,
        u: np.ndarray,
        reached: np.ndarray | None = None,
        approach: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """Reward terms of one decision step, all shaped [E].

        :param d_target: distance to the step's target after moving [m] (d_n and d_g).
        :param target_switched: the target was reached and the next subgoal became current.
        :param d_target_new: distance to the new target where switched [m].
        :param collided: a collision (any class) happened during the step.
        :param wrong_way: the robot drives against the lane direction.
        :param v: applied linear velocity [m/s]; ``w`` angular [rad/s]; ``u`` acceleration [m/s^2].
        :param reached: bool, the step's target was reached (subgoal switched or final goal
            reached); needed with ``d2_mode: reach``.
        :param approach: the closest approach d_g of Eq. 4 to the reached target [m]
            (:func:`closest_approach`); needed with ``d2_mode: reach``.
        :returns: mapping term name (see :data:`TERMS`) -> reward [E].
        """
        c = self.config
        d1 = c.d1_scale * (self.d_o - d_target)
        d1 = np.where(np.abs(d1) > c.d1_guard, 0.0, d1)
        if c.d2_mode == "per_step":
            d2 = np.maximum(0.0, c.d2_max - c.d2_slope * d_target)
        else:
            if reached is None or approach is None:
                raise ValueError("reward.d2_mode 'reach' needs the reached and approach arrays")
            d2 = np.where(reached, np.maximum(0.0, c.d2_max - c.d2_slope * approach), 0.0)
        terms = {
            "d1": d1,
            "d2": d2,
            "time": np.full_like(d1, c.time),
            "c": np.where(collided, c.collision, 0.0),
            "b": np.where(wrong_way, c.wrong_way, 0.0),
            "v": c.v_coef * np.maximum(0.0, np.asarray(v, np.float64) - c.v_min),
            "w": -np.minimum(c.w_cap, c.w_coef * np.square(np.asarray(w, np.float64))),
            "u": -np.minimum(c.u_cap, c.u_coef * np.square(np.asarray(u, np.float64))),
        }
        # refresh clock (Eq. 3, "updated every 10 time steps")
        self.t_since += self.control_dt
        refresh = self.t_since >= c.d1_refresh_s - 1e-9
        self.d_o = np.where(refresh, d_target, self.d_o)
        self.t_since = np.where(refresh, 0.0, self.t_since)
        # a new target restarts the record from its own distance
        self.d_o = np.where(target_switched, d_target_new, self.d_o)
        self.t_since = np.where(target_switched, 0.0, self.t_since)
        return terms


def total(terms: dict[str, np.ndarray]) -> np.ndarray:
    """Eq. 2: the sum of all terms."""
    return sum(terms[k] for k in TERMS)
