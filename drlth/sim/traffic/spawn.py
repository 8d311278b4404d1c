"""Initial lane states of vehicles and cyclists, spaced apart, with bounded attempts.

``spawn_vehicles`` / ``spawn_cyclists`` draw (lane, s) from a
``numpy.random.Generator`` (lanes weighted by length, junction lanes excluded
by default) and reject a draw that comes too close to an earlier one or to a
``keep_clear`` disc. After ``max_attempts`` draws per agent they raise
:class:`~drlth.errors.SpawnError`. ``write_env`` copies a spawn into one env of
a :class:`~drlth.sim.traffic.state.TrafficState`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from drlth.errors import SpawnError
from drlth.sim.rng import WeightedDraw
from drlth.sim.traffic.lanes import LaneGraph, lane_pose_at, point_index
from drlth.sim.traffic.params import CyclistParams, VehicleParams
from drlth.sim.traffic.state import TrafficState


@dataclass(frozen=True)
class LaneSpawn:
    """Initial states of n lane followers (all arrays (n,) except ``pos`` (n, 2))."""

    lane: np.ndarray  # int32
    s: np.ndarray  # float32 arc length [m]
    pos: np.ndarray  # float32 world [m]
    yaw: np.ndarray  # float32 [rad]
    vdes: np.ndarray  # float32 desired speed [m/s]
    length: np.ndarray  # float32 [m] (cyclists: 2 * radius)
    width: np.ndarray  # float32 [m] (cyclists: 2 * radius)
    d: np.ndarray  # float32 lateral offset from the lane centre, left positive [m]

    def __len__(self) -> int:
        return int(self.lane.shape[0])


_VEHICLE_DEFAULTS = VehicleParams()  # frozen: one shared default
_CYCLIST_DEFAULTS = CyclistParams()


def _keep_clear_array(keep_clear: Any) -> np.ndarray:
    if isinstance(keep_clear, np.ndarray):
        kc = np.ascontiguousarray(keep_clear, dtype=np.float64)
    else:
        kc = np.asarray(list(keep_clear) if keep_clear is not None else [], dtype=np.float64)
    return kc.reshape(-1, 3) if kc.size else np.zeros((0, 3))


def _candidate_lanes(graph: LaneGraph, min_length: float, allow_junction: bool) -> np.ndarray:
    ok = graph.lane_length >= min_length
    if not allow_junction:
        ok &= ~graph.lane_in_junction
    return np.flatnonzero(ok)


_DRAWS: dict[tuple, tuple[LaneGraph, list[int], WeightedDraw | None, list[float]]] = {}


def _lane_draw(
    graph: LaneGraph, min_length: float, allow_junction: bool
) -> tuple[list[int], WeightedDraw | None, list[float]]:
    """Candidate lanes, their length-weighted draw (stateless) and the lane lengths, cached."""
    key = (id(graph), min_length, allow_junction)
    hit = _DRAWS.get(key)
    if hit is not None and hit[0] is graph:
        return hit[1], hit[2], hit[3]
    lanes = _candidate_lanes(graph, min_length, allow_junction)
    weights = graph.lane_length[lanes].astype(np.float64)
    weights /= weights.sum() if weights.size else 1.0
    draw = WeightedDraw(weights) if lanes.size else None  # rng.choice(lanes.size, p=weights)
    if len(_DRAWS) >= 32:
        _DRAWS.clear()
    _DRAWS[key] = (graph, lanes.tolist(), draw, graph.lane_length.tolist())
    return _DRAWS[key][1], draw, _DRAWS[key][3]


@njit(cache=True)
def _py_max(a, b):
    # Python's max(a, b): the first of equal items (keeps the sign of a zero)
    return b if b > a else a


@njit(cache=True)
def _py_min(a, b):
    return b if b < a else a


class SpawnRule(NamedTuple):
    """The agents of one :func:`_spawn` call as :func:`_lane_candidate` takes them (all
    float64 but ``cyclist``)."""

    cyclist: bool  #: on the cyclists' riding line (else the lane centre)
    radius: float  #: the cyclist's radius [m] (0.0 for vehicles)
    edge_margin: float  #: the cyclist's margin to the lane edge [m] (0.0 for vehicles)
    half_length: float  #: [m]
    near: float  #: too close to any agent placed within this [m]
    far: float  #: too close to one heading the same way within this [m]


class PlacedAgents(NamedTuple):
    """The agents of a :func:`_spawn` call placed so far (the first n rows), read only."""

    xs: np.ndarray  #: float64 [N] x [m]
    ys: np.ndarray  #: float64 [N] y [m]
    yaws: np.ndarray  #: float64 [N] [rad]


@njit(cache=True)
def _lane_candidate(lane, s, rule, lanes, kc, placed, n):
    """(status, x, y, yaw, d) of a draw (lane, s) of the agents ``rule`` (a
    :class:`SpawnRule`) on ``lanes`` (a :class:`~drlth.sim.state.LaneArrays`): its pose on
    the riding line (lateral offset d, :func:`cyclist_offset` for cyclists, 0 for
    vehicles), with the arithmetic of the Python loop it replaced, and whether it is free:
    status 1 when it touches a keep-clear disc of ``kc`` (float64 [K, 3] x, y, r), else
    that of :func:`_gap_check` against the n agents of ``placed`` (a
    :class:`PlacedAgents`) placed so far (0 free, 1 too close, 2 undecided)."""
    cyclist, radius, edge_margin, half_length, near, far = rule
    lane_offsets, lane_xy, lane_s, lane_yaw, lane_width = lanes[:5]
    xs, ys, yaws = placed
    j = point_index(lane_offsets, lane_s, lane, s)
    x, y, yaw, w = lane_pose_at(lane_xy, lane_s, lane_yaw, lane_width, j, s)
    d = 0.0
    if cyclist:
        lim = _py_max(0.5 * w - radius - 0.05, 0.0)
        d = _py_min(_py_max(-(0.5 * w - edge_margin), -lim), lim)
    x -= d * math.sin(yaw)
    y += d * math.cos(yaw)
    for i in range(kc.shape[0]):
        if math.hypot(kc[i, 0] - x, kc[i, 1] - y) < kc[i, 2] + half_length:
            return 1, x, y, yaw, d
    return _gap_check(x, y, yaw, placed, n, near, far), x, y, yaw, d


@njit(cache=True)
def _below(d2, t):
    # is sqrt(d2) < t? 1 yes, 0 no, 2 too close to tell apart from rounding (ask math.hypot)
    if not t > 0.0:
        return 0
    if t < 1e-100 or t > 1e100:
        return 2
    t2 = t * t
    if d2 < t2 * (1.0 - 1e-9):
        return 1
    if d2 > t2 * (1.0 + 1e-9):
        return 0
    return 2


@njit(cache=True)
def _gap_check(x, y, yaw, placed, n, near, far):
    """The spacing test against the n agents of ``placed`` (a :class:`PlacedAgents`)
    placed so far: 0 clear, 1 too close, 2 undecided (a distance within rounding of a
    threshold: redo it with math.hypot).

    Too close to agent j: distance < ``near``, or < ``far`` when heading the same way
    (cos of the yaw difference > 0.5).
    """
    xs, ys, yaws = placed
    undecided = False
    for j in range(n):
        dx = xs[j] - x
        dy = ys[j] - y
        d2 = dx * dx + dy * dy
        r = _below(d2, near)
        if r == 0 and math.cos(yaws[j] - yaw) > 0.5:
            r = _below(d2, far)
        if r == 1:
            return 1
        if r == 2:
            undecided = True
    return 2 if undecided else 0


def _spawn(
    graph: LaneGraph,
    rng: np.random.Generator,
    n: int,
    what: str,
    half_length: float,
    half_width: float,
    min_gap: float,
    vrange: tuple[float, float],
    cyclist: CyclistParams | None,
    keep_clear: Any,
    allow_junction: bool,
    max_attempts: int,
) -> LaneSpawn:
    # cyclist: the riding-line offset (cyclist_offset) of these params; None: lane centre
    if not isinstance(n, (int, np.integer)) or n < 0:
        raise SpawnError(f"number of {what} must be a non-negative integer, got {n!r}")
    lanes, draw_lane, lane_length = _lane_draw(graph, 2.0 * half_length + 0.5, allow_junction)
    if n > 0 and len(lanes) == 0:
        raise SpawnError(f"cannot place {what}: no lane is long enough (or all are in junctions)")
    kc = _keep_clear_array(keep_clear)
    lane_arrays = graph.arrays()
    radius, edge_margin = (0.0, 0.0) if cyclist is None else (cyclist.radius, cyclist.edge_margin)
    near, far = 2.0 * half_length + 0.5, min_gap + 2.0 * half_length
    rule = SpawnRule(cyclist is not None, radius, edge_margin, half_length, near, far)
    out_lane, out_s, out_xy, out_yaw, out_d = [], [], [], [], []
    xs, ys, yaws = np.zeros(n), np.zeros(n), np.zeros(n)
    placed = PlacedAgents(xs, ys, yaws)
    for k in range(n):
        for _ in range(max_attempts):
            lane = lanes[draw_lane(rng)]
            length = lane_length[lane]
            s = float(rng.uniform(half_length, length - half_length))
            gap, x, y, yaw, d = _lane_candidate(lane, s, rule, lane_arrays, kc, placed, k)
            if gap == 2:  # the exact test, as it always was
                gap = 0
                for j in range(k):
                    dist = math.hypot(out_xy[j][0] - x, out_xy[j][1] - y)
                    aligned = math.cos(out_yaw[j] - yaw) > 0.5
                    if dist < near or (aligned and dist < far):
                        gap = 1
                        break
            if gap == 0:
                break
        else:
            raise SpawnError(
                f"cannot place {what} {k + 1} of {n} with a gap of {min_gap} m after "
                f"{max_attempts} attempts: too many for the lanes of this map"
            )
        out_lane.append(lane)
        out_s.append(s)
        out_xy.append((x, y))
        out_yaw.append(yaw)
        out_d.append(d)
        xs[k], ys[k], yaws[k] = x, y, yaw
    f32 = np.float32
    return LaneSpawn(
        lane=np.array(out_lane, np.int32),
        s=np.array(out_s, f32),
        pos=np.array(out_xy, f32).reshape(-1, 2),
        yaw=np.array(out_yaw, f32),
        vdes=rng.uniform(vrange[0], vrange[1], n).astype(f32),
        length=np.full(n, 2.0 * half_length, f32),
        width=np.full(n, 2.0 * half_width, f32),
        d=np.array(out_d, f32),
    )


def spawn_vehicles(
    graph: Any,
    rng: np.random.Generator,
    n: int,
    min_gap: float = 10.0,
    params: VehicleParams | None = None,
    keep_clear: Any = (),
    allow_junction: bool = False,
    max_attempts: int = 200,
) -> LaneSpawn:
    """Place ``n`` vehicles on lane centres, at least ``min_gap`` metres apart (net).

    :param graph: a LaneGraph or any object with the ``TownMap`` lane fields.
    :param keep_clear: iterable of (x, y, r) discs [m] no vehicle centre may come within
        r + half-length of (robot start, other agents).
    :raises SpawnError: when a vehicle cannot be placed in ``max_attempts`` draws.
    """
    p = params or _VEHICLE_DEFAULTS
    return _spawn(
        LaneGraph.from_town(graph),
        rng,
        n,
        "vehicle",
        0.5 * p.length,
        0.5 * p.width,
        min_gap,
        (p.vdes_min, p.vdes_max),
        None,
        keep_clear,
        allow_junction,
        max_attempts,
    )


def cyclist_offset(width: float, params: CyclistParams) -> float:
    """Lateral offset of the riding line [m] (negative = right of the centre) in a lane of width."""
    lim = max(0.5 * width - params.radius - 0.05, 0.0)
    return float(min(max(-(0.5 * width - params.edge_margin), -lim), lim))


def spawn_cyclists(
    graph: Any,
    rng: np.random.Generator,
    n: int,
    min_gap: float = 4.0,
    params: CyclistParams | None = None,
    keep_clear: Any = (),
    allow_junction: bool = False,
    max_attempts: int = 200,
) -> LaneSpawn:
    """Place ``n`` cyclists on their riding lines (near the right lane edge), spaced apart.

    Desired speeds are uniform in [speed_min, speed_max] (3-6 m/s by default).
    :raises SpawnError: when a cyclist cannot be placed in ``max_attempts`` draws.
    """
    p = params or _CYCLIST_DEFAULTS
    return _spawn(
        LaneGraph.from_town(graph),
        rng,
        n,
        "cyclist",
        p.radius,
        p.radius,
        min_gap,
        (p.speed_min, p.speed_max),
        p,
        keep_clear,
        allow_junction,
        max_attempts,
    )


def write_env(
    state: TrafficState,
    env: int,
    seed: int,
    vehicles: LaneSpawn | None = None,
    cyclists: LaneSpawn | None = None,
    initial_speed: float = 0.0,
) -> None:
    """Reset env ``env`` of ``state``: its turn seed, then the given agents (others inactive).

    ``initial_speed`` is the share of each agent's desired speed it starts with.
    :raises SpawnError: when a spawn holds more agents than the state's capacity.
    """
    state.env_seed[env] = np.uint64(seed)
    for prefix, sp in (("veh", vehicles), ("cyc", cyclists)):
        act = getattr(state, f"{prefix}_active")
        act[env] = False
        n = 0 if sp is None else len(sp)
        if n > act.shape[1]:
            raise SpawnError(f"{n} {prefix} agents exceed the capacity {act.shape[1]}")
        getattr(state, f"{prefix}_speed")[env] = 0.0
        if sp is None or n == 0:
            continue
        sl = slice(0, n)
        getattr(state, f"{prefix}_lane")[env, sl] = sp.lane
        getattr(state, f"{prefix}_s")[env, sl] = sp.s
        getattr(state, f"{prefix}_nchg")[env, sl] = 0
        getattr(state, f"{prefix}_pos")[env, sl] = sp.pos
        getattr(state, f"{prefix}_yaw")[env, sl] = sp.yaw
        getattr(state, f"{prefix}_vdes")[env, sl] = sp.vdes
        getattr(state, f"{prefix}_speed")[env, sl] = initial_speed * sp.vdes
        if prefix == "veh":
            state.veh_length[env, sl] = sp.length
            state.veh_width[env, sl] = sp.width
        else:
            state.cyc_radius[env, sl] = 0.5 * sp.width
            state.cyc_d[env, sl] = sp.d
        act[env, sl] = True
