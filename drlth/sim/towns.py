r"""Tasks on any town: scaled Table I rows, the longest route a lane graph hosts, scenario files.

Table I gives Task 1 and Task 2 only for Town01, 02, 03 and 07. A town without
a row (one imported with ``drlth maps import``) gets Town02's task scaled by
its size (docs/DECISIONS.md, "Tasks on imported towns"):

.. math::

    q = \bigl(\Lambda(\text{town}) / \Lambda(\text{Town02})\bigr)^{1/4}, \qquad
    L_k = \max\Bigl(L_{\min},\ \min\bigl(q\,L^{02}_k,\;
        f_h\,L_{\max} / (1 + \sigma)\bigr)\Bigr), \qquad
    n_k = \max\bigl(1, \operatorname{round}(n^{02}_k\,L_k / L^{02}_k)\bigr)

with :math:`\Lambda` the total length of the lanes outside junctions (the
exponent :data:`SIZE_EXPONENT` is fitted to Table I's other towns),
:math:`L^{02}_k` and :math:`n^{02}_k` Town02's route length and counts of task
k (pedestrians, cyclists, vehicles, parked cars, barriers; a count that is 0
on Town02 stays 0), :math:`L_{\max}` the longest route the lane graph hosts
(:func:`longest_route_m`), :math:`\sigma` the route spread and
:math:`f_h` = :data:`HOST_FRACTION`, :math:`L_{\min}` =
:data:`MIN_ROUTE_LENGTH_M`. Every other field is Town02's. A town too small for
even :math:`L_{\min}` (or for a route length a scenario file asks for) is
refused when an environment is made, by :func:`check_route_fits`, with the
longest route its lane graph can host in the message.

A scenario file (``--scenario FILE``) is a YAML mapping of
:class:`~drlth.sim.scenario.ScenarioConfig` fields that override the task's.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from drlth.config import load_dataclass, read_yaml, to_dict
from drlth.errors import ConfigError, SpawnError
from drlth.sim.scenario import ScenarioConfig, task_scenario

#: The town whose Table I rows the others are scaled from.
REFERENCE_TOWN = "Town02"
#: Total length of Town02's lanes outside junctions [m] (the packaged map; a test checks it).
REFERENCE_LANE_LENGTH_M = 2112.43
#: Exponent of the size ratio: least squares in log space of Table I's route lengths of
#: Town01, 03 and 07 (both tasks) over their lane-length ratio to Town02 gives 0.23; 1/2 (the
#: exponent of a square grid) would overestimate all three by 24-75 % (*decision*).
SIZE_EXPONENT = 0.25
#: Share of the longest hostable route that the longest drawn route may use: room for the
#: random start point on the first lane and for random successor choices (*decision*).
HOST_FRACTION = 0.75
#: Shortest mean route of a scaled task [m] (two subgoals); a town that cannot host it is
#: refused by :func:`check_route_fits`.
MIN_ROUTE_LENGTH_M = 20.0
#: The scaled count fields, with the caps of :class:`ScenarioConfig` (None: no cap).
COUNT_FIELDS: dict[str, int | None] = {
    "pedestrians": 400,
    "cyclists": 100,
    "vehicles": 100,
    "parked_cars": None,
    "barriers": None,
}


def lane_length_outside_junctions(town) -> float:
    """Total length [m] of the town's lanes outside junctions (its size measure)."""
    length = np.asarray(town.lane_length, np.float64)
    return float(np.sum(length[~np.asarray(town.lane_in_junction)]))


def route_start_lanes(town) -> np.ndarray:
    """Lanes a route may start on, as :func:`~drlth.sim.scenario.sample_route` picks them."""
    length = np.asarray(town.lane_length)
    return np.nonzero(~np.asarray(town.lane_in_junction) & (length > 5.0))[0]


def longest_route_m(town) -> float:
    """The longest route [m] the lane graph hosts, ``math.inf`` when it is unbounded.

    A route starts on a lane of :func:`route_start_lanes` and follows successors,
    as :func:`~drlth.sim.scenario.sample_route` does. When a cycle is reachable
    from a start lane a route may go round it, so any length fits (``inf``);
    otherwise the reachable graph is acyclic and the answer is its longest path,
    start lane included. One depth-first pass, O(lanes + links).
    """
    length = np.asarray(town.lane_length, np.float64).tolist()
    offsets = np.asarray(town.succ_offsets).tolist()
    succ = np.asarray(town.succ).tolist()
    best = [-1.0] * len(length)  # longest path starting with lane k; -1: not done
    on_path = [False] * len(length)
    top = 0.0
    for root in route_start_lanes(town).tolist():
        if best[root] < 0.0:
            stack = [(root, offsets[root])]  # (lane, index of its next successor to visit)
            on_path[root] = True
            while stack:
                k, i = stack[-1]
                if i < offsets[k + 1]:
                    stack[-1] = (k, i + 1)
                    nxt = succ[i]
                    if on_path[nxt]:
                        return math.inf  # a cycle: routes of any length exist
                    if best[nxt] < 0.0:
                        on_path[nxt] = True
                        stack.append((nxt, offsets[nxt]))
                    continue
                stack.pop()
                on_path[k] = False
                tail = max((best[s] for s in succ[offsets[k] : offsets[k + 1]]), default=0.0)
                best[k] = length[k] + tail
        top = max(top, best[root])
    return top


def check_route_fits(town, scenario: ScenarioConfig) -> None:
    """Refuse a scenario whose longest drawn route cannot fit on ``town``'s lane graph.

    Episodes draw route lengths up to ``route_length_m * (1 + route_spread)``.
    :raises SpawnError: naming the longest route the lane graph hosts.
    """
    need = scenario.route_length_m * (1.0 + scenario.route_spread)
    longest = longest_route_m(town)
    if need > longest:
        raise SpawnError(
            f"town {town.name!r} cannot host routes of {need:.1f} m (scenario.route_length_m "
            f"{scenario.route_length_m:.1f} m x (1 + route_spread {scenario.route_spread:g})): "
            f"the longest route its lane graph can host is {longest:.1f} m; lower "
            f"route_length_m to {longest / (1.0 + scenario.route_spread):.1f} m or less "
            "(--scenario FILE)"
        )


def _scaled(count: int, factor: float, cap: int | None) -> int:
    if count <= 0:
        return 0
    n = max(1, int(math.floor(count * factor + 0.5)))
    return n if cap is None else min(n, cap)


def town_task_scenario(town: str, task: int) -> ScenarioConfig:
    """Task ``task`` on ``town`` without a Table I row: Town02's, scaled (module docstring).

    :raises MapError: unknown town.
    """
    from drlth.maps import load_town

    tm = load_town(town)
    ref = task_scenario(REFERENCE_TOWN, task)
    q = (lane_length_outside_junctions(tm) / REFERENCE_LANE_LENGTH_M) ** SIZE_EXPONENT
    host = HOST_FRACTION * longest_route_m(tm) / (1.0 + ref.route_spread)
    length = round(max(MIN_ROUTE_LENGTH_M, min(q * ref.route_length_m, host)), 2)
    factor = length / ref.route_length_m
    counts = {k: _scaled(getattr(ref, k), factor, cap) for k, cap in COUNT_FIELDS.items()}
    return dataclasses.replace(ref, town=town, route_length_m=length, **counts)


def read_scenario_file(path: str | Path) -> dict[str, Any]:
    """The overrides of a scenario YAML file: a mapping of :class:`ScenarioConfig` fields.

    Keys are checked strictly here; values when the overrides meet a scenario
    (:func:`apply_scenario_overrides`, or the env's strict config loader).
    :raises ConfigError: missing file, not a mapping, or an unknown key (named).
    """
    data = read_yaml(path)
    valid = {f.name for f in dataclasses.fields(ScenarioConfig) if f.init}
    unknown = sorted(k for k in data if k not in valid)
    if unknown:
        raise ConfigError(
            f"scenario file {path}: unknown key(s) {', '.join(map(str, unknown))}; "
            f"valid keys: {', '.join(sorted(valid))}"
        )
    return data


def apply_scenario_overrides(base: ScenarioConfig, overrides: dict[str, Any]) -> ScenarioConfig:
    """``base`` with the fields of ``overrides`` replaced, checked strictly (types, ranges)."""
    return load_dataclass(ScenarioConfig, {**to_dict(base), **overrides}, "scenario")
