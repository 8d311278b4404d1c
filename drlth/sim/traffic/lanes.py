"""The lane-centre graph as traffic sees it, and Numba helpers to walk it.

The graph is the CSR layout of ``drlth.maps.TownMap`` (docs/ARCHITECTURE.md):
lane ``k`` owns the points ``lane_offsets[k]:lane_offsets[k + 1]`` of
``lane_xy`` / ``lane_s`` / ``lane_yaw`` / ``lane_width`` (ordered in travel
direction) and its successors are ``succ[succ_offsets[k]:succ_offsets[k + 1]]``.

Agents that follow lanes keep ``(lane, s)``: a lane index and the arc length
on it [m]. At the end of a lane they continue on a successor picked by a
counter-based hash of (per-env seed, agent class, agent index, number of lane
changes so far), so a trajectory depends only on the seed and never on the
order of evaluation or the size of the batch; a look-ahead can recompute the
same future lanes without storing them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from drlth.errors import MapError
from drlth.sim.rng import hash4
from drlth.sim.state import LaneArrays

#: Agent classes mixed into the successor hash, so vehicles and cyclists with the
#: same index do not take the same turns. int64 values, not Python ints: a literal
#: argument would compile the kernels it is passed to once per class.
CLASS_VEHICLE = np.int64(1)
CLASS_CYCLIST = np.int64(2)


@dataclass(frozen=True)
class LaneGraph:
    """The lane-centre graph in CSR form (the fields of ``TownMap`` of the same names).

    Shapes: ``lane_offsets`` (L+1,) int32, ``lane_xy`` (P, 2) float32, ``lane_s``,
    ``lane_yaw``, ``lane_width`` (P,) float32, ``lane_length`` (L,) float32,
    ``succ_offsets`` (L+1,) int32, ``succ`` (S,) int32, ``lane_in_junction`` (L,) bool.
    """

    lane_offsets: np.ndarray
    lane_xy: np.ndarray
    lane_s: np.ndarray
    lane_yaw: np.ndarray
    lane_width: np.ndarray
    lane_length: np.ndarray
    succ_offsets: np.ndarray
    succ: np.ndarray
    lane_in_junction: np.ndarray

    def __post_init__(self) -> None:
        casts = {
            "lane_offsets": np.int32,
            "lane_xy": np.float32,
            "lane_s": np.float32,
            "lane_yaw": np.float32,
            "lane_width": np.float32,
            "lane_length": np.float32,
            "succ_offsets": np.int32,
            "succ": np.int32,
            "lane_in_junction": np.bool_,
        }
        for name, dtype in casts.items():
            arr = np.ascontiguousarray(np.asarray(getattr(self, name)), dtype=dtype)
            object.__setattr__(self, name, arr)
        n_lanes = self.lane_offsets.shape[0] - 1
        n_points = self.lane_xy.shape[0]
        if n_lanes < 1:
            raise MapError("lane graph has no lanes")
        if self.lane_xy.ndim != 2 or self.lane_xy.shape[1] != 2:
            raise MapError(f"lane_xy must have shape (P, 2), got {self.lane_xy.shape}")
        for name in ("lane_s", "lane_yaw", "lane_width"):
            if getattr(self, name).shape != (n_points,):
                raise MapError(f"{name} must have shape ({n_points},)")
        for name in ("lane_length", "lane_in_junction"):
            if getattr(self, name).shape != (n_lanes,):
                raise MapError(f"{name} must have shape ({n_lanes},)")
        if self.succ_offsets.shape != (n_lanes + 1,):
            raise MapError(f"succ_offsets must have shape ({n_lanes + 1},)")
        if self.lane_offsets[0] != 0 or self.lane_offsets[-1] != n_points:
            raise MapError("lane_offsets must start at 0 and end at the number of points")
        if np.any(np.diff(self.lane_offsets) < 2):
            raise MapError("every lane needs at least 2 points")
        if self.succ_offsets[0] != 0 or self.succ_offsets[-1] != self.succ.shape[0]:
            raise MapError("succ_offsets must start at 0 and end at len(succ)")
        if self.succ.size and (self.succ.min() < 0 or self.succ.max() >= n_lanes):
            raise MapError("succ holds a lane index out of range")
        for arr in (self.lane_xy, self.lane_s, self.lane_width, self.lane_length):
            if not np.all(np.isfinite(arr)):
                raise MapError("lane graph holds non-finite values")
        if np.any(self.lane_length <= 0.0):
            raise MapError("every lane needs a positive length")

    @property
    def n_lanes(self) -> int:
        """Number of lanes L."""
        return int(self.lane_offsets.shape[0] - 1)

    @classmethod
    def from_town(cls, town: Any) -> LaneGraph:
        """The graph of any object with the ``TownMap`` lane fields (a TownMap, a LaneGraph)."""
        if isinstance(town, LaneGraph):
            return town
        try:
            return cls(**{name: getattr(town, name) for name in cls.__dataclass_fields__})
        except AttributeError as exc:
            raise MapError(f"object has no lane graph field: {exc}") from None

    @classmethod
    def from_polylines(
        cls,
        polylines: list[np.ndarray],
        widths: list[float] | float,
        successors: list[list[int]],
        in_junction: list[bool] | None = None,
    ) -> LaneGraph:
        """Build a graph from lane-centre polylines (each (P_k, 2), in travel direction).

        Arc length and yaw come from the point differences. Mostly for tests and
        hand-made maps.
        """
        n = len(polylines)
        if len(successors) != n:
            raise MapError("one successor list per lane is needed")
        if np.isscalar(widths):
            widths = [float(widths)] * n
        xy, s, yaw, wid, length, offsets = [], [], [], [], [], [0]
        for k, pts in enumerate(polylines):
            pts = np.asarray(pts, dtype=np.float64)
            d = np.diff(pts, axis=0)
            seg = np.hypot(d[:, 0], d[:, 1])
            sk = np.concatenate([[0.0], np.cumsum(seg)])
            yk = np.arctan2(d[:, 1], d[:, 0])
            yk = np.concatenate([yk, yk[-1:]])
            xy.append(pts)
            s.append(sk)
            yaw.append(yk)
            wid.append(np.full(len(pts), widths[k]))
            length.append(sk[-1])
            offsets.append(offsets[-1] + len(pts))
        succ_offsets = np.concatenate([[0], np.cumsum([len(x) for x in successors])])
        succ = np.array([j for x in successors for j in x], dtype=np.int32)
        return cls(
            lane_offsets=np.array(offsets),
            lane_xy=np.concatenate(xy),
            lane_s=np.concatenate(s),
            lane_yaw=np.concatenate(yaw),
            lane_width=np.concatenate(wid),
            lane_length=np.array(length),
            succ_offsets=succ_offsets,
            succ=succ,
            lane_in_junction=np.zeros(n, bool) if in_junction is None else np.array(in_junction),
        )

    def arrays(self) -> LaneArrays:
        """The eight arrays the kernels take."""
        return LaneArrays(
            self.lane_offsets,
            self.lane_xy,
            self.lane_s,
            self.lane_yaw,
            self.lane_width,
            self.lane_length,
            self.succ_offsets,
            self.succ,
        )

    def pose(self, lane: int, s: float) -> tuple[float, float, float, float]:
        """(x, y, yaw, width) of the lane centre at arc length ``s`` (clamped to the lane)."""
        j = point_index(self.lane_offsets, self.lane_s, lane, s)
        return lane_pose_at(self.lane_xy, self.lane_s, self.lane_yaw, self.lane_width, j, s)


@njit(cache=True)
def point_index(lane_offsets, lane_s, lane, s):
    """Index j of the lane point that starts the segment holding arc length ``s``.

    ``lane_offsets[lane] <= j < lane_offsets[lane + 1] - 1``; s before the lane
    gives the first segment, s after it the last (binary search).
    """
    lo = lane_offsets[lane]
    hi = lane_offsets[lane + 1] - 2  # last segment start
    if s <= lane_s[lo]:
        return lo
    if s >= lane_s[hi]:
        return hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if lane_s[mid] <= s:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def lane_pose_at(lane_xy, lane_s, lane_yaw, lane_width, j, s):
    """(x, y, yaw, width) at arc length ``s`` on the segment starting at point j.

    Linear in position and width; the yaw is the segment's direction blended
    with the point yaws (wrap-safe). ``s`` outside the segment extrapolates
    along it, which keeps ends of lanes continuous.
    """
    x0 = lane_xy[j, 0]
    y0 = lane_xy[j, 1]
    x1 = lane_xy[j + 1, 0]
    y1 = lane_xy[j + 1, 1]
    ds = lane_s[j + 1] - lane_s[j]
    t = (s - lane_s[j]) / ds if ds > 1e-9 else 0.0
    x = x0 + t * (x1 - x0)
    y = y0 + t * (y1 - y0)
    tc = min(max(t, 0.0), 1.0)
    y_a = lane_yaw[j]
    dyaw = lane_yaw[j + 1] - y_a
    dyaw = math.atan2(math.sin(dyaw), math.cos(dyaw))
    yaw = y_a + tc * dyaw
    w = lane_width[j] + tc * (lane_width[j + 1] - lane_width[j])
    return x, y, yaw, w


@njit(cache=True)
def lane_xy_at(lane_xy, lane_s, j, s):
    """(x, y) at arc length ``s`` on the segment starting at point j (no yaw: cheaper)."""
    ds = lane_s[j + 1] - lane_s[j]
    t = (s - lane_s[j]) / ds if ds > 1e-9 else 0.0
    x = lane_xy[j, 0] + t * (lane_xy[j + 1, 0] - lane_xy[j, 0])
    y = lane_xy[j, 1] + t * (lane_xy[j + 1, 1] - lane_xy[j, 1])
    return x, y


@njit(cache=True)
def choose_successor(succ_offsets, succ, seed, cls, agent, count, lane):
    """The successor of ``lane`` taken by agent (cls, agent) at its ``count``-th lane change.

    -1 when the lane has no successor (a dead end).
    """
    a = succ_offsets[lane]
    n = succ_offsets[lane + 1] - a
    if n == 0:
        return -1
    if n == 1:
        return succ[a]
    h = hash4(np.uint64(seed), np.int64(cls), np.int64(agent), np.int64(count))
    return succ[a + np.int64(h % np.uint64(n))]


class PathStart(NamedTuple):
    """Where :func:`sample_path` starts: an agent on its lane, and what picks its
    successor lanes (:func:`choose_successor`)."""

    seed: np.uint64  #: uint64 the env's seed of the traffic's draws
    cls: int  #: agent class (``CLASS_VEHICLE``, ``CLASS_CYCLIST``)
    agent: int  #: int64 the agent's index in its class
    lane: int  #: the agent's lane (its ``lane`` array's dtype)
    s: float  #: float64 arc length on the lane [m]
    count: int  #: lane changes so far (its ``nchg`` array's dtype)


@njit(cache=True)
def sample_path(lanes, start, ds, n_max, path):
    """Sample the centre line ahead of ``start`` (a :class:`PathStart`: (lane, s)) on
    ``lanes`` (a :class:`~drlth.sim.state.LaneArrays`) every ``ds`` metres, across
    successor lanes.

    Writes up to ``n_max`` points into ``path`` (float64 [3, K]): rows px, py (world [m])
    and pd (path distance from (lane, s) [m]); the first point is (lane, s) itself.
    Returns (n, dead_end): n points written and ``dead_end`` the path distance to the end
    of a lane without successor (``inf`` if none within the samples); then the
    last point is exactly that end.
    """
    lane_offsets, lane_xy, lane_s, _, _, lane_length, succ_offsets, succ = lanes
    seed, cls, agent, lane, s, count = start
    px = path[0]
    py = path[1]
    pd = path[2]
    j = point_index(lane_offsets, lane_s, lane, s)
    cur = lane
    sl = s
    cnt = count
    base = -s  # path distance of arc length 0 on the current lane [m]
    dead = math.inf
    n = 0
    for k in range(n_max):
        d = k * ds
        sl = d - base
        length = lane_length[cur]
        ended = False
        while sl > length:
            nxt = choose_successor(succ_offsets, succ, seed, cls, agent, cnt, cur)
            if nxt < 0:
                ended = True
                break
            base += length
            sl -= length
            cur = nxt
            cnt += 1
            length = lane_length[cur]
            j = lane_offsets[cur]
        if ended:
            dead = base + length
            end_j = lane_offsets[cur + 1] - 2
            x, y = lane_xy_at(lane_xy, lane_s, end_j, length)
            px[n] = x
            py[n] = y
            pd[n] = dead
            n += 1
            break
        hi = lane_offsets[cur + 1] - 2
        while j < hi and lane_s[j + 1] <= sl:
            j += 1
        x, y = lane_xy_at(lane_xy, lane_s, j, sl)
        px[n] = x
        py[n] = y
        pd[n] = d
        n += 1
    return n, dead


@njit(cache=True)
def project_on_lane(lane_offsets, lane_xy, lane_s, lane, x, y, s_guess, window):
    """Arc length of the point of ``lane`` nearest to (x, y), searched near ``s_guess``.

    Looks at the segments within ``window`` points of the guess; the result may
    exceed the lane length (or be negative) when the point lies past an end, so
    the caller can move on to the next lane.
    """
    j0 = point_index(lane_offsets, lane_s, lane, s_guess)
    lo = max(lane_offsets[lane], j0 - window)
    hi = min(lane_offsets[lane + 1] - 2, j0 + window)
    last = lane_offsets[lane + 1] - 2
    first = lane_offsets[lane]
    best_d = math.inf
    best_s = s_guess
    for j in range(lo, hi + 1):
        ax = lane_xy[j, 0]
        ay = lane_xy[j, 1]
        bx = lane_xy[j + 1, 0] - ax
        by = lane_xy[j + 1, 1] - ay
        ll = bx * bx + by * by
        if ll < 1e-12:
            continue
        t = ((x - ax) * bx + (y - ay) * by) / ll
        tc = t
        if tc < 0.0 and j != first:
            tc = 0.0
        if tc > 1.0 and j != last:
            tc = 1.0
        qx = ax + tc * bx - x
        qy = ay + tc * by - y
        d = qx * qx + qy * qy
        if d < best_d:
            best_d = d
            best_s = lane_s[j] + tc * (lane_s[j + 1] - lane_s[j])
    return best_s
