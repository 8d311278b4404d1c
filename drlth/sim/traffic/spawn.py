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
from typing import Any

import numpy as np

from drlth.errors import SpawnError
from drlth.sim.rng import WeightedDraw
from drlth.sim.traffic.lanes import LaneGraph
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


def _keep_clear_array(keep_clear: Any) -> np.ndarray:
    kc = np.asarray(list(keep_clear) if keep_clear is not None else [], dtype=np.float64)
    return kc.reshape(-1, 3) if kc.size else np.zeros((0, 3))


def _candidate_lanes(graph: LaneGraph, min_length: float, allow_junction: bool) -> np.ndarray:
    ok = graph.lane_length >= min_length
    if not allow_junction:
        ok &= ~graph.lane_in_junction
    return np.flatnonzero(ok)


def _spawn(
    graph: LaneGraph,
    rng: np.random.Generator,
    n: int,
    what: str,
    half_length: float,
    half_width: float,
    min_gap: float,
    vrange: tuple[float, float],
    offset_fn: Any,
    keep_clear: Any,
    allow_junction: bool,
    max_attempts: int,
) -> LaneSpawn:
    if not isinstance(n, (int, np.integer)) or n < 0:
        raise SpawnError(f"number of {what} must be a non-negative integer, got {n!r}")
    lanes = _candidate_lanes(graph, 2.0 * half_length + 0.5, allow_junction)
    if n > 0 and lanes.size == 0:
        raise SpawnError(f"cannot place {what}: no lane is long enough (or all are in junctions)")
    kc = _keep_clear_array(keep_clear)
    weights = graph.lane_length[lanes].astype(np.float64)
    weights /= weights.sum() if weights.size else 1.0
    out_lane, out_s, out_xy, out_yaw, out_d = [], [], [], [], []
    draw_lane = WeightedDraw(weights) if n > 0 else None  # rng.choice(lanes.size, p=weights)
    for k in range(n):
        for _ in range(max_attempts):
            lane = int(lanes[draw_lane(rng)])
            length = float(graph.lane_length[lane])
            s = float(rng.uniform(half_length, length - half_length))
            x, y, yaw, w = graph.pose(lane, s)
            d = offset_fn(w)
            x -= d * math.sin(yaw)
            y += d * math.cos(yaw)
            if kc.shape[0] and np.any(
                np.hypot(kc[:, 0] - x, kc[:, 1] - y) < kc[:, 2] + half_length
            ):
                continue
            ok = True
            for j in range(len(out_lane)):
                dist = math.hypot(out_xy[j][0] - x, out_xy[j][1] - y)
                aligned = math.cos(out_yaw[j] - yaw) > 0.5
                if dist < 2.0 * half_length + 0.5 or (
                    aligned and dist < min_gap + 2.0 * half_length
                ):
                    ok = False
                    break
            if ok:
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
    p = params or VehicleParams()
    return _spawn(
        LaneGraph.from_town(graph),
        rng,
        n,
        "vehicle",
        0.5 * p.length,
        0.5 * p.width,
        min_gap,
        (p.vdes_min, p.vdes_max),
        lambda w: 0.0,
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
    p = params or CyclistParams()
    return _spawn(
        LaneGraph.from_town(graph),
        rng,
        n,
        "cyclist",
        p.radius,
        p.radius,
        min_gap,
        (p.speed_min, p.speed_max),
        lambda w: cyclist_offset(w, p),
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
