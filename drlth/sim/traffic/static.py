"""Static obstacles at the road side: parked cars and barriers.

Both are oriented boxes aligned with a right-most driving lane (one whose right
neighbour is not a driving cell), outside junctions:

- a parked car (4.5 m x 1.9 m) sits with its inner side ``lane_clearance``
  metres right of the lane centre, so a car of up to ``2 * lane_clearance`` m
  width still passes in its lane; the rest of it lies over the outer part of
  the lane, the shoulder, a parking lane or the kerb;
- a barrier (2.0 m x 0.4 m) stands on the road edge, reaching
  ``barrier_intrusion`` metres into the lane.

Placement draws from a ``numpy.random.Generator`` with a bounded number of
attempts per obstacle and raises :class:`~drlth.errors.SpawnError` naming the
obstacle that did not fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from drlth.errors import ConfigError, MapError, SpawnError
from drlth.sim.rng import WeightedDraw
from drlth.sim.traffic.lanes import LaneGraph, lane_pose_at, point_index

# Surface codes of docs/ARCHITECTURE.md (drlth.maps.Surface)
VOID, DRIVING, SHOULDER, SIDEWALK, PARKING, JUNCTION = range(6)


@dataclass(frozen=True)
class StaticParams:
    """Sizes [m] and placement rules of static obstacles."""

    parked_length: float = 4.5
    """Parked car length [m]."""
    parked_width: float = 1.9
    """Parked car width [m]."""
    parked_height: float = 1.5
    """Parked car height [m] (what the sensors see)."""
    barrier_length: float = 2.0
    """Barrier length [m]."""
    barrier_width: float = 0.4
    """Barrier width [m]."""
    barrier_height: float = 1.0
    """Barrier height [m]."""
    lane_clearance: float = 1.2
    """Lateral distance from the lane centre to a parked car's inner side [m]."""
    barrier_intrusion: float = 0.2
    """How far a barrier reaches into the lane from its edge [m]."""
    end_margin: float = 3.0
    """Minimum distance of an obstacle from either end of its lane [m] (junction mouths)."""
    spacing: float = 0.5
    """Minimum free distance between two static obstacles [m]."""
    max_attempts: int = 200
    """Draws per obstacle before giving up."""

    def __post_init__(self) -> None:
        for name in (
            "parked_length",
            "parked_width",
            "parked_height",
            "barrier_length",
            "barrier_width",
            "barrier_height",
        ):
            if not getattr(self, name) > 0.0:
                raise ConfigError(f"StaticParams.{name} must be > 0")
        if self.max_attempts < 1:
            raise ConfigError("StaticParams.max_attempts must be >= 1")


def boxes_overlap(a: np.ndarray, b: np.ndarray, inflate: float = 0.0) -> bool:
    """True when two oriented boxes (cx, cy, yaw, hl, hw) overlap (separating axes).

    ``inflate`` [m] grows both half extents, so boxes closer than 2 * inflate count.
    """
    ca, sa, cb, sb = math.cos(a[2]), math.sin(a[2]), math.cos(b[2]), math.sin(b[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    ahl, ahw, bhl, bhw = a[3] + inflate, a[4] + inflate, b[3] + inflate, b[4] + inflate
    for ux, uy in ((ca, sa), (-sa, ca), (cb, sb), (-sb, cb)):
        ra = ahl * abs(ca * ux + sa * uy) + ahw * abs(-sa * ux + ca * uy)
        rb = bhl * abs(cb * ux + sb * uy) + bhw * abs(-sb * ux + cb * uy)
        if abs(dx * ux + dy * uy) >= ra + rb:
            return False
    return True


class Box(NamedTuple):
    """One oriented box, all float64: the kernels' form of a (cx, cy, yaw, hl, hw) row."""

    cx: float  #: centre x [m]
    cy: float  #: centre y [m]
    yaw: float  #: [rad]
    hl: float  #: half-length [m]
    hw: float  #: half-width [m]


class StaticRule(NamedTuple):
    """The obstacle of one :func:`_static_candidate` draw and the placement rules
    (:class:`StaticParams`)."""

    parked: bool  #: a parked car (else a barrier)
    hl: float  #: float64 half-length [m]
    hw: float  #: float64 half-width [m]
    lane_clearance: float  #: float64 [m]
    barrier_intrusion: float  #: float64 [m]
    inflate: float  #: float64 half the spacing between two obstacles [m]


class StaticRaster(NamedTuple):
    """The town raster :func:`_static_candidate` checks a box against, read only."""

    surface: np.ndarray  #: uint8 [Y, X] surface codes
    allowed: np.ndarray  #: bool [Y, X] cells a static obstacle may cover
    ox: float  #: float64 grid origin x [m]
    oy: float  #: float64 grid origin y [m]
    res: float  #: float64 grid cell size [m]


def _box_cells_ok(box: np.ndarray, allowed: np.ndarray, origin: np.ndarray, res: float) -> bool:
    # every sample of the box (spacing <= res/2) on an allowed cell of the raster
    cx, cy, yaw, hl, hw = (float(v) for v in box)
    nu = max(int(math.ceil(2 * hl / (0.5 * res))), 1) + 1
    nv = max(int(math.ceil(2 * hw / (0.5 * res))), 1) + 1
    box = Box(cx, cy, yaw, hl, hw)
    return bool(_box_cells_kernel(box, nu, nv, allowed, float(origin[0]), float(origin[1]), res))


@njit(cache=True)
def _linspace_at(start, stop, num, k):
    # element k of numpy.linspace(start, stop, num) (num >= 2), bit for bit
    if k == num - 1:
        return stop
    delta = stop - start
    step = delta / (num - 1)
    if step == 0.0:
        return (k / (num - 1)) * delta + start
    return k * step + start


@njit(cache=True)
def _box_cells_kernel(box, nu, nv, allowed, ox, oy, res):
    # the samples of an nu x nv grid over the box (a Box); False at the first one off the
    # allowed cells
    cx, cy, yaw, hl, hw = box
    c = math.cos(yaw)
    s = math.sin(yaw)
    ny, nx = allowed.shape
    # x = cx + c * u - s * v evaluates as (cx + c * u) - s * v: the terms of u and of v
    # are computed once (the same products and sums, in the same order)
    sv = np.empty(nv)
    cv = np.empty(nv)
    for j in range(nv):
        v = _linspace_at(-hw, hw, nv, j)
        sv[j] = s * v
        cv[j] = c * v
    for i in range(nu):
        u = _linspace_at(-hl, hl, nu, i)
        xu = cx + c * u
        yu = cy + s * u
        for j in range(nv):
            x = xu - sv[j]
            y = yu + cv[j]
            col = math.floor((x - ox) / res)
            row = math.floor((y - oy) / res)
            if col < 0 or row < 0 or col >= nx or row >= ny:
                return False
            if not allowed[int(row), int(col)]:
                return False
    return True


@njit(cache=True)
def _boxes_overlap_kernel(a, b, inflate):
    # boxes_overlap on two Box, the same operations in the same order
    a0, a1, a2, a3, a4 = a
    b0, b1, b2, b3, b4 = b
    ca = math.cos(a2)
    sa = math.sin(a2)
    cb = math.cos(b2)
    sb = math.sin(b2)
    dx = b0 - a0
    dy = b1 - a1
    ahl = a3 + inflate
    ahw = a4 + inflate
    bhl = b3 + inflate
    bhw = b4 + inflate
    for k in range(4):
        if k == 0:
            ux, uy = ca, sa
        elif k == 1:
            ux, uy = -sa, ca
        elif k == 2:
            ux, uy = cb, sb
        else:
            ux, uy = -sb, cb
        ra = ahl * abs(ca * ux + sa * uy) + ahw * abs(-sa * ux + ca * uy)
        rb = bhl * abs(cb * ux + sb * uy) + bhw * abs(-sb * ux + cb * uy)
        if abs(dx * ux + dy * uy) >= ra + rb:
            return False
    return True


@njit(cache=True)
def _clip(x, lo, hi):
    # numpy.clip of one float (NaN stays NaN)
    if x < lo:
        x = lo
    if x > hi:
        x = hi
    return x


@njit(cache=True)
def _static_candidate(lane, s, rule, lanes, raster, placed, n_placed, kc):
    """The box of one draw (lane, s) of the obstacle ``rule`` (a :class:`StaticRule`) on
    ``lanes`` (a :class:`~drlth.sim.state.LaneArrays`) and whether it passes every check of
    :func:`place_static_obstacles` (lane edge, ``raster`` (a :class:`StaticRaster`),
    spacing to the first ``n_placed`` rows of ``placed`` (float64 [N, 5] boxes),
    keep-clear discs ``kc`` (float64 [K, 3] x, y, r))."""
    parked, hl, hw, lane_clearance, barrier_intrusion, inflate = rule
    lane_offsets, lane_xy, lane_s, lane_yaw, lane_width = lanes[:5]
    surface, allowed, ox, oy, res = raster
    j = point_index(lane_offsets, lane_s, lane, s)
    x, y, yaw, lw = lane_pose_at(lane_xy, lane_s, lane_yaw, lane_width, j, s)
    nx = -math.sin(yaw)
    ny = math.cos(yaw)  # left normal
    # right-most lane: no driving cell just beyond its right edge
    edge = 0.5 * lw + 0.5
    col = math.floor((x - edge * nx - ox) / res)
    row = math.floor((y - edge * ny - oy) / res)
    if 0 <= row < surface.shape[0] and 0 <= col < surface.shape[1]:
        code = surface[int(row), int(col)]
        if code == DRIVING or code == JUNCTION:
            return False, 0.0, 0.0, 0.0
    if parked:
        off = lane_clearance + hw
    else:
        off = 0.5 * lw + hw - barrier_intrusion
    cx = x - off * nx
    cy = y - off * ny
    # (the checks are pure, so their order does not change the outcome: cheapest first)
    for q in range(n_placed):
        other = Box(placed[q, 0], placed[q, 1], placed[q, 2], placed[q, 3], placed[q, 4])
        if _boxes_overlap_kernel(Box(cx, cy, yaw, hl, hw), other, inflate):
            return False, 0.0, 0.0, 0.0
    if kc.shape[0]:
        ca = math.cos(yaw)
        sa = math.sin(yaw)
        for i in range(kc.shape[0]):
            dx = kc[i, 0] - cx
            dy = kc[i, 1] - cy
            lx = _clip(ca * dx + sa * dy, -hl, hl)
            ly = _clip(-sa * dx + ca * dy, -hw, hw)
            qx = cx + ca * lx - sa * ly
            qy = cy + sa * lx + ca * ly
            if math.hypot(kc[i, 0] - qx, kc[i, 1] - qy) <= kc[i, 2]:
                return False, 0.0, 0.0, 0.0
    nu = max(int(math.ceil(2 * hl / (0.5 * res))), 1) + 1
    nv = max(int(math.ceil(2 * hw / (0.5 * res))), 1) + 1
    if not _box_cells_kernel(Box(cx, cy, yaw, hl, hw), nu, nv, allowed, ox, oy, res):
        return False, 0.0, 0.0, 0.0
    return True, cx, cy, yaw


_TABLES: dict[int, tuple[Any, np.ndarray, LaneGraph, np.ndarray, dict]] = {}


def _town_tables(town: Any, surface: np.ndarray) -> tuple[LaneGraph, np.ndarray, dict]:
    """The lane graph, the allowed-cell raster and a cache of lane draws of ``town``.

    Computed once per town object; the lane-draw cache maps (obstacle length, end margin)
    to the candidate lanes and their length-weighted :class:`WeightedDraw` (stateless), and
    ``"lane_length"`` to the lane lengths as a list.
    """
    hit = _TABLES.get(id(town))
    if hit is not None and hit[0] is town and hit[1] is surface:
        return hit[2], hit[3], hit[4]
    graph = LaneGraph.from_town(town)
    # a static obstacle may lie on road, shoulder, parking or kerb; never in a junction or void
    allowed = np.isin(surface, (DRIVING, SHOULDER, SIDEWALK, PARKING))
    if len(_TABLES) >= 8:
        _TABLES.clear()
    _TABLES[id(town)] = (town, surface, graph, allowed, {})
    return graph, allowed, _TABLES[id(town)][4]


def place_static_obstacles(
    town: Any,
    rng: np.random.Generator,
    n_parked: int,
    n_barriers: int,
    keep_clear: Any = (),
    params: StaticParams | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Place parked cars then barriers at the road side of a town.

    :param town: a ``TownMap`` or any object with ``surface`` (Y, X) uint8, ``origin`` (2,),
        ``resolution`` and the lane-graph fields.
    :param keep_clear: iterable of (x, y, r) discs [m] no obstacle may touch (robot start,
        goal, route points, spawned agents).
    :returns: ``boxes`` [Ms, 5] float32 (cx, cy, yaw, half-length, half-width), parked cars
        first, and ``heights`` [Ms] float32 [m]; Ms = n_parked + n_barriers.
    :raises SpawnError: when an obstacle cannot be placed in ``params.max_attempts`` draws.
    """
    p = params or StaticParams()
    for name, n in (("n_parked", n_parked), ("n_barriers", n_barriers)):
        if not isinstance(n, (int, np.integer)) or n < 0:
            raise SpawnError(f"{name} must be a non-negative integer, got {n!r}")
    try:
        surface = np.asarray(town.surface)
        origin = np.asarray(town.origin, dtype=np.float64)
        res = float(town.resolution)
    except AttributeError as exc:
        raise MapError(f"static obstacles need a town raster: {exc}") from None
    graph, allowed, lane_draws = _town_tables(town, surface)
    if isinstance(keep_clear, np.ndarray):
        kc = np.ascontiguousarray(keep_clear, dtype=np.float64).reshape(-1, 3)
    else:
        kc = np.asarray(list(keep_clear), dtype=np.float64).reshape(-1, 3)
    ox, oy = float(origin[0]), float(origin[1])
    if "lane_length" not in lane_draws:
        lane_draws["lane_length"] = graph.lane_length.tolist()
    lane_length = lane_draws["lane_length"]
    lane_arrays = graph.arrays()
    raster = StaticRaster(surface, allowed, ox, oy, res)

    kinds = [("parked car", p.parked_length, p.parked_width, p.parked_height)] * n_parked
    kinds += [("barrier", p.barrier_length, p.barrier_width, p.barrier_height)] * n_barriers
    placed = np.zeros((len(kinds), 5), np.float64)  # the boxes placed so far (float64)
    heights: list[float] = []
    count = {"parked car": 0, "barrier": 0}
    for what, length, width, height in kinds:
        count[what] += 1
        hl, hw = 0.5 * length, 0.5 * width
        key = (length, p.end_margin)
        if key not in lane_draws:
            lanes = np.flatnonzero(
                ~graph.lane_in_junction & (graph.lane_length >= length + 2.0 * p.end_margin)
            )
            w = graph.lane_length[lanes].astype(np.float64)
            if lanes.size:
                w /= w.sum()
            lane_draws[key] = (lanes.tolist(), WeightedDraw(w) if lanes.size else None)
        lanes, draw_lane = lane_draws[key]  # draw_lane(rng): rng.choice(len(lanes), p=w)
        total = n_parked if what == "parked car" else n_barriers
        if len(lanes) == 0:
            raise SpawnError(f"cannot place {what} {count[what]} of {total}: no lane long enough")
        n_placed = len(heights)
        lo = p.end_margin + hl
        rule = StaticRule(
            what == "parked car", hl, hw, p.lane_clearance, p.barrier_intrusion, 0.5 * p.spacing
        )
        for _ in range(p.max_attempts):
            lane = lanes[draw_lane(rng)]
            s = float(rng.uniform(lo, lane_length[lane] - lo))
            # the checks of the loop this replaced, one Numba call (_static_candidate)
            ok, cx, cy, yaw = _static_candidate(
                lane, s, rule, lane_arrays, raster, placed, n_placed, kc
            )
            if ok:
                placed[n_placed] = (cx, cy, yaw, hl, hw)
                heights.append(height)
                break
        else:
            raise SpawnError(
                f"cannot place {what} {count[what]} of {total} at the road side after "
                f"{p.max_attempts} attempts (no free right-most lane edge outside junctions)"
            )
    boxes = placed.astype(np.float32)
    return boxes, np.array(heights, dtype=np.float32)
