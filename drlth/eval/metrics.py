"""Per-episode metrics on a recorded trajectory, and their aggregation.

A trajectory is K + 1 rows sampled at the control rate: row 0 is the state
after ``reset`` (its ``v, w`` are the robot's velocity then), row k >= 1 the
state after control step k, whose ``v, w`` are the command applied during that
step. This is the layout of ``trajectories/*.csv`` (``t, x, y, yaw, v, w``).

Definitions (DESIGN.md section 3; *decisions* where the paper is silent):

* **SR**: share of episodes whose outcome is ``"success"`` (goal reached without
  collision before the time limit), with a Wilson 95 % interval.
* **AT** [s]: mean episode duration over *successful* episodes.
* **ALV** [m/s]: mean of the applied linear command v over the control steps
  (rows 1..K) of an episode; averaged over successful episodes.
* **AAV** [rad/s]: mean of |w| over the control steps; averaged over successful
  episodes.
* **PS** [rad/step]: mean absolute heading change per control step,
  ``mean_k |wrap(yaw_k - yaw_{k-1})|``; averaged over successful episodes. Also
  reported per metre of path (``ps_per_m`` [rad/m] = total |heading change| /
  path length).
* path length [m]: sum of the segment lengths between consecutive rows.
* minimum pedestrian distance [m]: minimum over the rows of the env's
  ``min_ped_dist`` (inf when no pedestrian was ever present).
* discomfort frequency: share of control steps whose ``min_ped_dist`` is below a
  threshold (0.5 m by default).

Failed episodes keep their per-episode values in ``episodes.csv`` so that any
other aggregation can be recomputed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drlth.eval.stats import bootstrap_mean_ci, wilson_interval

#: Collision classes reported by the env's ``info["collision"]``.
COLLISION_CLASSES = ("pedestrian", "cyclist", "vehicle", "static", "offroad")
#: Episode outcomes.
OUTCOMES = ("success", "collision", "timeout")
#: Default discomfort threshold on ``min_ped_dist`` [m].
DISCOMFORT_DIST_M = 0.5


def wrap_angle(a):
    """Wrap angles [rad] to [-pi, pi)."""
    return (np.asarray(a, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def path_length(x, y) -> float:
    """Length [m] of the polyline through the points (x, y) ([K+1] each)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.size < 2:
        return 0.0
    return float(np.hypot(np.diff(x), np.diff(y)).sum())


def heading_changes(yaw) -> np.ndarray:
    """Absolute wrapped heading change per control step [rad], shape [K]."""
    yaw = np.asarray(yaw, dtype=np.float64)
    if yaw.size < 2:
        return np.zeros(0)
    return np.abs(wrap_angle(np.diff(yaw)))


#: Below this speed [m/s] the robot counts as standing (collision statistics).
STANDING_SPEED = 0.1


@dataclass(frozen=True)
class EpisodeMetrics:
    """Metrics of one episode (one row of ``episodes.csv`` without its identity)."""

    outcome: str  #: "success", "collision" or "timeout"
    collision: str  #: collision class or ""
    steps: int  #: control steps K
    time_s: float  #: episode duration [s]
    path_length_m: float  #: [m]
    alv: float  #: mean v over the steps [m/s]
    aav: float  #: mean |w| over the steps [rad/s]
    ps: float  #: mean |heading change| per step [rad]
    ps_per_m: float  #: total |heading change| / path length [rad/m] (nan if no motion)
    min_ped_dist_m: float  #: [m], inf when no pedestrian
    discomfort_freq: float  #: share of steps with min_ped_dist < threshold
    route_length_m: float | None = None  #: length of the episode's route [m] (None: unknown)
    s_per_m: float | None = None  #: time_s / route_length_m [s/m] (None: unknown)
    v_end: float = math.nan  #: robot speed at the last row (at contact for a collision) [m/s]


def episode_metrics(
    t,
    x,
    y,
    yaw,
    v,
    w,
    outcome: str,
    collision: str = "",
    min_ped_dist=None,
    discomfort_dist_m: float = DISCOMFORT_DIST_M,
    route_length_m: float = math.nan,
) -> EpisodeMetrics:
    """Metrics of one trajectory of K + 1 rows (see the module docstring).

    :param t, x, y, yaw, v, w: arrays [K+1] (s, m, m, rad, m/s, rad/s).
    :param outcome: the episode's outcome.
    :param collision: collision class ("" when none).
    :param min_ped_dist: array [K+1] of the env's minimum pedestrian distance [m]
        (inf / nan where no pedestrian), or None.
    :param discomfort_dist_m: discomfort threshold [m].
    :param route_length_m: the route's length [m], for ``s_per_m`` (time per metre of
        route, the measure by which the scenarios are calibrated against Table II).
    """
    if outcome not in OUTCOMES:
        raise ValueError(f"unknown outcome {outcome!r}; expected one of {OUTCOMES}")
    t = np.asarray(t, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    k = max(int(t.size) - 1, 0)
    length = path_length(x, y)
    dyaw = heading_changes(yaw)
    if k > 0:
        alv = float(v[1:].mean())
        aav = float(np.abs(w[1:]).mean())
        ps = float(dyaw.mean())
        time_s = float(t[-1] - t[0])
    else:
        alv = aav = ps = 0.0
        time_s = 0.0
    ps_per_m = float(dyaw.sum() / length) if length > 1e-9 else math.nan
    if min_ped_dist is None:
        mpd, disc = math.inf, 0.0
    else:
        d = np.asarray(min_ped_dist, dtype=np.float64)
        d = np.where(np.isnan(d), np.inf, d)
        mpd = float(d.min()) if d.size else math.inf
        steps = d[1:] if d.size > 1 else d
        disc = float((steps < discomfort_dist_m).mean()) if steps.size else 0.0
    return EpisodeMetrics(
        outcome=outcome,
        collision=collision if outcome == "collision" else "",
        steps=k,
        time_s=time_s,
        path_length_m=length,
        alv=alv,
        aav=aav,
        ps=ps,
        ps_per_m=ps_per_m,
        min_ped_dist_m=mpd,
        discomfort_freq=disc,
        route_length_m=float(route_length_m) if route_length_m > 0 else None,
        s_per_m=time_s / route_length_m if route_length_m > 0 else None,
        v_end=float(v[-1]) if v.size else math.nan,
    )


def _mean(values) -> float:
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def summarize(rows: list[dict], seed: int = 0, n_resamples: int = 2000) -> dict:
    """Aggregate episode rows (dicts with the :class:`EpisodeMetrics` fields) of one cell.

    Returns the summary record of DESIGN.md section 6: ``episodes``, ``success``,
    ``collision``, ``timeout``, ``sr`` with ``sr_lo``/``sr_hi`` (Wilson 95 %),
    ``at_s``, ``alv``, ``aav``, ``ps`` (means over successful episodes, each with
    ``*_lo``/``*_hi`` seeded bootstrap 95 % bounds), plus ``ps_per_m``,
    ``path_length_m``, ``min_ped_dist_m`` (min over all episodes),
    ``discomfort_freq`` (mean over all episodes), ``collision_rate``,
    ``timeout_rate`` with Wilson bounds, ``collision_<class>`` counts, ``s_per_m``
    (mean time per metre of route over successes) and ``ped_collision_standing_share``
    (share of pedestrian collisions with the robot slower than
    :data:`STANDING_SPEED` at contact: the pedestrian walked into a standing robot).
    """
    n = len(rows)
    outcomes = [r["outcome"] for r in rows]
    n_succ = outcomes.count("success")
    n_coll = outcomes.count("collision")
    n_time = outcomes.count("timeout")
    succ = [r for r in rows if r["outcome"] == "success"]
    out: dict = {"episodes": n, "success": n_succ, "collision": n_coll, "timeout": n_time}
    out["sr"] = n_succ / n if n else math.nan
    out["sr_lo"], out["sr_hi"] = wilson_interval(n_succ, n)
    for i, key in enumerate(("at_s", "alv", "aav", "ps", "ps_per_m", "path_length_m")):
        src = "time_s" if key == "at_s" else key
        vals = [float(r[src]) for r in succ]
        out[key] = _mean(vals)
        if key in ("at_s", "alv", "aav", "ps"):
            out[f"{key}_lo"], out[f"{key}_hi"] = bootstrap_mean_ci(
                vals, seed=seed + i, n_resamples=n_resamples
            )
    mpd = [float(r["min_ped_dist_m"]) for r in rows]
    out["min_ped_dist_m"] = float(min(mpd)) if mpd else math.nan
    out["discomfort_freq"] = _mean([float(r["discomfort_freq"]) for r in rows])
    out["collision_rate"] = n_coll / n if n else math.nan
    out["collision_rate_lo"], out["collision_rate_hi"] = wilson_interval(n_coll, n)
    out["timeout_rate"] = n_time / n if n else math.nan
    out["timeout_rate_lo"], out["timeout_rate_hi"] = wilson_interval(n_time, n)
    for c in COLLISION_CLASSES:
        out[f"collision_{c}"] = sum(
            1 for r in rows if r["outcome"] == "collision" and r.get("collision") == c
        )
    out["s_per_m"] = _mean([_num(r.get("s_per_m")) for r in succ])
    ped = [r for r in rows if r["outcome"] == "collision" and r.get("collision") == "pedestrian"]
    v_end = [_num(r.get("v_end")) for r in ped]
    known = [v for v in v_end if math.isfinite(v)]
    out["ped_collision_standing_share"] = (
        sum(v < STANDING_SPEED for v in known) / len(known) if known else math.nan
    )
    return out


def _num(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan
