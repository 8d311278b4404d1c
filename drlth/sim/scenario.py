"""Scenarios: Table I's tasks, the curriculum stages and the density sweep.

A :class:`ScenarioConfig` says what to spawn; :func:`sample_route` and
:func:`sample_pedestrians` place the robot's route and the crowd on a
:class:`~drlth.maps.TownMap` from a seeded ``numpy.random.Generator``.
Placement uses a bounded number of attempts and raises
:class:`~drlth.errors.SpawnError` naming what did not fit, never loops forever.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from drlth.errors import ConfigError, SpawnError

#: Table I of the paper: (pedestrians, cyclists, vehicles, mean route length [m]).
TABLE_I: dict[tuple[str, int], tuple[int, int, int, float]] = {
    ("Town02", 1): (5, 2, 5, 127.32),
    ("Town02", 2): (46, 8, 12, 184.01),
    ("Town01", 1): (6, 2, 5, 150.85),
    ("Town01", 2): (60, 12, 18, 241.12),
    ("Town03", 1): (12, 4, 9, 207.69),
    ("Town03", 2): (75, 17, 23, 301.58),
    ("Town07", 1): (5, 2, 5, 110.64),
    ("Town07", 2): (38, 8, 10, 150.79),
}
TOWNS = ("Town01", "Town02", "Town03", "Town07")

#: Normalised density levels of Tables III-IV and the segment of the sweep.
DENSITY_LEVELS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
DENSITY_SEGMENT_LENGTH_M = 30.0
DENSITY_SEGMENT_WIDTH_M = 8.0
DENSITY_MAX_PEDESTRIANS = 30  # 0.125 pedestrians / m^2 on 240 m^2


@dataclass(frozen=True)
class ScenarioConfig:
    """What one episode contains. Counts are exact; lengths in metres."""

    town: str = "Town02"
    pedestrians: int = 5
    cyclists: int = 2
    vehicles: int = 5
    parked_cars: int = 4
    """Static parked cars at the road side."""
    barriers: int = 2
    """Static barriers at road edges."""
    route_length_m: float = 127.32
    """Mean route length; each episode draws uniformly within +-route_spread."""
    route_spread: float = 0.2
    """Relative half-width of the route length distribution."""
    subgoal_spacing_m: float = 10.0
    """Distance between subgoals along the route [m]."""
    subgoal_max_deviation_m: float | None = 0.5
    """When set, a subgoal is added halfway (in arc length) between two whose straight line
    strays further than this from the route, until none does or the two lie within 2 m
    (:func:`curve_subgoals`): the straight legs to the subgoals then keep to the lane in
    turns as on straight road. ``None``: subgoals every ``subgoal_spacing_m`` only (the
    project's scenarios before 2026-12-18's ninth session). Decided on tuning seeds
    (docs/DECISIONS.md, "Subgoals in curves")."""
    ped_on_route_fraction: float = 0.7
    """Share of pedestrians whose home is on the robot's route (road crowded where it drives)."""
    ped_standing_fraction: float = 0.15
    """Share of pedestrians that stand still."""
    ped_ignore_robot_fraction: float = 0.1
    """Share of pedestrians that do not avoid the robot."""
    ped_wander_radius_m: float = 8.0
    """Pedestrian goals are drawn within this radius of their home point."""
    crowd_model: str = "orca"
    """Crowd model name (``orca`` or ``social_force``): the local avoidance."""
    crowd: str = "sidewalk"
    """Where the crowd walks (:mod:`drlth.sim.walkers`): ``sidewalk``, CARLA-like walkers
    homed on sidewalks that cross at the crossings in front of junctions and, for a share
    ``cross_factor`` of their legs, between them (the default of Table I's tasks); or
    ``road``, the first build's crowd homed on and around the route, carriageway included
    (the harder ``Task2Crowded`` variant and the density sweep)."""
    cross_factor: float = 0.1
    """Sidewalk crowd: probability that a new leg crosses the road between crossings
    (CARLA's ``set_pedestrians_cross_factor``); calibrated in docs/EVALUATION.md."""
    crosswalk_m: float = 4.0
    """Depth of the crosswalk band in front of each junction [m]."""
    ped_route_band_m: float | None = None
    """Homes of the on-route share lie within this distance of the route, across it
    (``None``: 6 m for the road crowd, 12 m for the sidewalk crowd)."""
    density: float | None = None
    """Normalised density of the sweep; when set, the episode is the 30 m x 8 m segment."""

    def __post_init__(self) -> None:
        for name in ("pedestrians", "cyclists", "vehicles", "parked_cars", "barriers"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise ConfigError(f"scenario.{name} must be a non-negative integer, got {v!r}")
        if self.pedestrians > 400 or self.vehicles > 100 or self.cyclists > 100:
            raise ConfigError(
                "scenario counts too large "
                f"(pedestrians {self.pedestrians} <= 400, vehicles {self.vehicles} <= 100, "
                f"cyclists {self.cyclists} <= 100)"
            )
        if not (self.route_length_m > 0 and math.isfinite(self.route_length_m)):
            raise ConfigError(
                f"scenario.route_length_m must be positive, got {self.route_length_m}"
            )
        if not 0 <= self.route_spread < 1:
            raise ConfigError("scenario.route_spread must be in [0, 1)")
        for name in ("ped_on_route_fraction", "ped_standing_fraction", "ped_ignore_robot_fraction"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"scenario.{name} must be in [0, 1], got {v}")
        if self.subgoal_spacing_m <= 0:
            raise ConfigError("scenario.subgoal_spacing_m must be positive")
        if self.subgoal_max_deviation_m is not None and not (
            self.subgoal_max_deviation_m > 0 and math.isfinite(self.subgoal_max_deviation_m)
        ):
            raise ConfigError("scenario.subgoal_max_deviation_m must be positive (or null)")
        if self.crowd not in ("sidewalk", "road"):
            raise ConfigError(f"scenario.crowd must be sidewalk or road, got {self.crowd!r}")
        if not 0.0 <= self.cross_factor <= 1.0:
            raise ConfigError(f"scenario.cross_factor must be in [0, 1], got {self.cross_factor}")
        if not (self.crosswalk_m >= 0 and math.isfinite(self.crosswalk_m)):
            raise ConfigError("scenario.crosswalk_m must be a finite number >= 0")
        if self.ped_route_band_m is not None and not self.ped_route_band_m > 0:
            raise ConfigError("scenario.ped_route_band_m must be positive (or null)")
        if self.density is not None and not 0.0 <= self.density <= 1.0:
            raise ConfigError(f"scenario.density must be in [0, 1], got {self.density}")


def task_scenario(town: str, task: int, **overrides) -> ScenarioConfig:
    """Table I's scenario for ``town`` and ``task`` (1 conventional, 2 crowded).

    A town without a Table I row (an imported map) gets Town02's task scaled by
    its size: :func:`drlth.sim.towns.town_task_scenario`.
    """
    if task not in (1, 2):
        raise ConfigError(f"unknown task {task!r}; Table I has tasks 1 and 2")
    if town not in TOWNS:
        from drlth.sim.towns import town_task_scenario  # it builds on this function

        return replace(town_task_scenario(town, task), **overrides)
    p, c, v, length = TABLE_I[(town, task)]
    base = ScenarioConfig(
        town=town,
        pedestrians=p,
        cyclists=c,
        vehicles=v,
        parked_cars=4 if task == 1 else 8,
        barriers=2 if task == 1 else 4,
        route_length_m=length,
    )
    return replace(base, **overrides)


def curriculum_stage(stage: int, **overrides) -> ScenarioConfig:
    """The paper's two curriculum stages on Town02: 1 conventional (Task 1), 2 crowded (Task 2)."""
    if stage not in (1, 2):
        raise ConfigError(f"unknown curriculum stage {stage!r}; stages are 1 and 2")
    return task_scenario("Town02", stage, **overrides)


def density_scenario(density: float, **overrides) -> ScenarioConfig:
    """The density sweep: Town02 segment of 30 m x 8 m, round(density * 30) pedestrians."""
    if not 0.0 <= density <= 1.0:
        raise ConfigError(f"normalised density must be in [0, 1], got {density}")
    n = int(round(density * DENSITY_MAX_PEDESTRIANS))
    base = ScenarioConfig(
        town="Town02",
        pedestrians=n,
        cyclists=0,
        vehicles=0,
        parked_cars=0,
        barriers=0,
        route_length_m=DENSITY_SEGMENT_LENGTH_M + 20.0,
        route_spread=0.0,
        ped_on_route_fraction=1.0,
        density=density,
        crowd="road",
    )
    return replace(base, **overrides)


# ----------------------------------------------------------------------------- routes


@dataclass(frozen=True)
class Route:
    """A robot route along the lane graph.

    :ivar lanes: lane indices in travel order.
    :ivar points: [P, 2] world points every ~1 m from start to goal.
    :ivar yaw: [P] travel direction at each point [rad].
    :ivar subgoals: [G, 2] subgoals, the last one is the final goal.
    :ivar length: route length [m].
    """

    lanes: tuple[int, ...]
    points: np.ndarray
    yaw: np.ndarray
    subgoals: np.ndarray
    length: float


@njit(cache=True)
def _segs(xy):
    """Segment lengths [n-1] and arc length [n] of a polyline [n, 2]: bit for bit
    ``np.linalg.norm(np.diff(xy, axis=0), axis=1)`` and ``[0, *cumsum(...)]``."""
    n = xy.shape[0]
    seg = np.empty(max(n - 1, 0))
    s = np.empty(n)
    if n:
        s[0] = 0.0
    for i in range(1, n):
        dx = xy[i, 0] - xy[i - 1, 0]
        dy = xy[i, 1] - xy[i - 1, 1]
        seg[i - 1] = math.sqrt(dx * dx + dy * dy)
        s[i] = s[i - 1] + seg[i - 1]
    return seg, s


@njit(cache=True)
def _cut(xy, s, lo, hi, p0x, p0y, p1x, p1y):
    """[p0, the points of xy with lo <= s <= hi, p1] without the points closer than
    1e-6 m to the one before them (the first point stays)."""
    m = 0
    for i in range(xy.shape[0]):
        if s[i] >= lo and s[i] <= hi:
            m += 1
    cut = np.empty((m + 2, 2))
    cut[0, 0] = p0x
    cut[0, 1] = p0y
    k = 1
    for i in range(xy.shape[0]):
        if s[i] >= lo and s[i] <= hi:
            cut[k, 0] = xy[i, 0]
            cut[k, 1] = xy[i, 1]
            k += 1
    cut[k, 0] = p1x
    cut[k, 1] = p1y
    out = np.empty((m + 2, 2))
    out[0, 0] = cut[0, 0]  # element by element: a row copy compiles Numba's shape-error path
    out[0, 1] = cut[0, 1]
    n = 1
    for i in range(1, m + 2):
        dx = cut[i, 0] - cut[i - 1, 0]
        dy = cut[i, 1] - cut[i - 1, 1]
        if math.sqrt(dx * dx + dy * dy) > 1e-6:
            out[n, 0] = cut[i, 0]
            out[n, 1] = cut[i, 1]
            n += 1
    return out[:n]


def _resample(xy: np.ndarray, step: float) -> np.ndarray:
    s = _segs(xy)[1]
    n = max(2, int(math.floor(s[-1] / step)) + 1)
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])], axis=1)


@dataclass(frozen=True)
class _RouteTables:
    """What route sampling reads of a town, as lists and float64 arrays (built once)."""

    starts: np.ndarray  # lanes a route may start on
    lane_length: list
    lane_offsets: list
    succ_offsets: list
    succ: list
    lane_xy: np.ndarray  # float64 [P, 2]
    joins: dict  # (lane, next lane) -> the next lane's first point repeats the lane's last


_ROUTE_TABLES: dict[int, tuple[object, _RouteTables]] = {}


def _route_tables(town) -> _RouteTables:
    hit = _ROUTE_TABLES.get(id(town))
    if hit is not None and hit[0] is town:
        return hit[1]
    lane_length = np.asarray(town.lane_length)
    tables = _RouteTables(
        starts=np.nonzero(~np.asarray(town.lane_in_junction) & (lane_length > 5.0))[0],
        lane_length=lane_length.tolist(),
        lane_offsets=np.asarray(town.lane_offsets).tolist(),
        succ_offsets=np.asarray(town.succ_offsets).tolist(),
        succ=np.asarray(town.succ).tolist(),
        lane_xy=np.asarray(town.lane_xy, np.float64),
        joins={},
    )
    if len(_ROUTE_TABLES) >= 8:
        _ROUTE_TABLES.clear()
    _ROUTE_TABLES[id(town)] = (town, tables)
    return tables


def curve_subgoals(
    pts: np.ndarray, ps: np.ndarray, sg_s: np.ndarray, max_deviation: float
) -> np.ndarray:
    """Arc lengths of the subgoals ``sg_s`` with subgoals added where the route curves.

    Between two consecutive targets (the route's start, then each subgoal) whose chord
    passes further than ``max_deviation`` from a route point between them, a target is
    added at the arc length halfway between the two, recursively, until every chord keeps
    within ``max_deviation`` or its two ends lie within 2 m of arc of each other.

    :param pts: [P, 2] route points; ``ps`` [P] their arc lengths.
    :param sg_s: [G] increasing arc lengths of the subgoals (the last one the goal).
    :returns: [G'] increasing arc lengths, ``sg_s`` among them.
    """
    out: list[float] = []

    def at(t: float) -> np.ndarray:
        return np.array([np.interp(t, ps, pts[:, 0]), np.interp(t, ps, pts[:, 1])])

    def split(a: float, b: float) -> None:
        if b - a > 2.0:
            inner = (ps > a) & (ps < b)
            if inner.any():
                p, q = at(a), at(b)
                d = q - p
                r = pts[inner] - p
                dev = np.abs(d[0] * r[:, 1] - d[1] * r[:, 0]) / max(float(np.hypot(*d)), 1e-9)
                if float(dev.max()) > max_deviation:
                    m = 0.5 * (a + b)
                    split(a, m)
                    split(m, b)
                    return
        out.append(b)

    prev = 0.0
    for b in np.asarray(sg_s, np.float64).tolist():
        split(prev, b)
        prev = b
    return np.asarray(out)


def route_from_lanes(
    town,
    lanes: list[int],
    start_s: float,
    length: float,
    spacing: float,
    max_deviation: float | None = None,
) -> Route:
    """Cut a route of ``length`` metres starting at ``start_s`` on ``lanes[0]``; subgoals
    every ``spacing`` metres, and in curves as :func:`curve_subgoals` adds them when
    ``max_deviation`` is set."""
    tab = _route_tables(town)
    offsets, lane_xy, joins = tab.lane_offsets, tab.lane_xy, tab.joins
    pieces = []
    prev = None
    for k in lanes:
        a, b = offsets[k], offsets[k + 1]
        if prev is not None:
            dup = joins.get((prev, k))
            if dup is None:
                last = lane_xy[offsets[prev + 1] - 1]
                dup = joins[(prev, k)] = bool(np.linalg.norm(last - lane_xy[a]) < 1e-6)
            if dup:
                a += 1
        pieces.append(lane_xy[a:b])
        prev = k
    xy = np.concatenate(pieces)
    s = _segs(xy)[1]
    t0, t1 = start_s, min(start_s + length, s[-1])
    px, py = np.interp([t0, t1], s, xy[:, 0]), np.interp([t0, t1], s, xy[:, 1])
    cut = _cut(xy, s, start_s - 1e-9, start_s + length + 1e-9, px[0], py[0], px[1], py[1])
    pts = _resample(cut, 1.0)
    d = pts[1:] - pts[:-1]
    yaw = np.arctan2(d[:, 1], d[:, 0])
    yaw = np.concatenate([yaw, yaw[-1:]])
    seg, ps = _segs(pts)
    total = float(np.sum(seg))
    n_sub = max(1, int(math.ceil(total / spacing - 1e-6)))
    sg_s = np.minimum(np.arange(1, n_sub + 1) * spacing, total)
    if max_deviation is not None:
        sg_s = curve_subgoals(pts, ps, sg_s, max_deviation)
    subgoals = np.stack([np.interp(sg_s, ps, pts[:, 0]), np.interp(sg_s, ps, pts[:, 1])], axis=1)
    return Route(tuple(int(k) for k in lanes), pts, yaw, subgoals, total)


def sample_route(
    town,
    rng: np.random.Generator,
    length: float,
    spacing: float,
    max_attempts: int = 200,
    max_deviation: float | None = None,
) -> Route:
    """A random route of ``length`` metres along the lane graph, in travel direction.

    Starts on a lane outside junctions, follows random successors.
    :raises SpawnError: when no route of that length is found in ``max_attempts``.
    """
    tab = _route_tables(town)
    n_lanes = len(tab.lane_length)
    starts, lane_length, succ_offsets, succ = (
        tab.starts,
        tab.lane_length,
        tab.succ_offsets,
        tab.succ,
    )
    if len(starts) == 0:
        raise SpawnError(f"map {town.name} has no lane outside junctions to start a route on")
    for _ in range(max_attempts):
        k = int(rng.choice(starts))
        start_s = float(rng.uniform(0.0, max(0.0, lane_length[k] - 5.0)))
        lanes = [k]
        acc = lane_length[k] - start_s
        ok = True
        while acc < length:
            a, b = succ_offsets[lanes[-1]], succ_offsets[lanes[-1] + 1]
            if b <= a or len(lanes) > 4 * n_lanes:
                ok = False
                break
            nxt = succ[a + int(rng.integers(b - a))]
            lanes.append(nxt)
            acc += lane_length[nxt]
        if ok:
            return route_from_lanes(town, lanes, start_s, length, spacing, max_deviation)
    from drlth.sim.towns import longest_route_m

    longest = longest_route_m(town)
    if length > longest:
        raise SpawnError(
            f"no route of {length:.1f} m fits on {town.name}: the longest route its lane graph "
            f"can host is {longest:.1f} m"
        )
    host = f" (the longest route its lane graph can host is {longest:.1f} m)"
    raise SpawnError(
        f"could not find a route of {length:.1f} m on {town.name} in {max_attempts} attempts"
        + (host if math.isfinite(longest) else "")
    )
