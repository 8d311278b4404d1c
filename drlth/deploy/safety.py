"""A safety layer with the semantics of Nav2's Collision Monitor, on raw LiDAR points.

Zones are polygons in the base frame (:class:`~drlth.deploy.config.Zone`):

* ``stop``: at least ``min_points`` points inside -> zero;
* ``slowdown``: -> the command times ``slowdown_ratio``;
* ``limit``: -> |v| <= ``linear_limit``, |w| <= ``angular_limit``;
* ``approach``: the footprint is moved along the command (unicycle arc) in steps of
  ``simulation_time_step`` up to ``time_before_collision``; if ``min_points`` points are
  inside it first at time t, the command is scaled by t / ``time_before_collision``, so
  that the contact stays ``time_before_collision`` ahead (Nav2's ``change_ratio``).

The most restrictive result wins (the lowest resulting speed; stop above all). Fail-closed:
no point source yet, or one older than ``source_timeout_s``, is STOP; a non-finite command
is dropped and turned into a stop. After any stop, zeros go out for ``stop_hold_s``
(bounded) before motion is allowed again. Last, w is multiplied by ``angular_scale`` (the
paper halves it indoors). The layer is pure numpy and has no clock of its own: every call
carries ``now``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drlth.deploy.config import RobotConfig, Zone

#: Tolerance of every time comparison [s]: clocks that count 0.1 s steps in floating point
#: and clocks in integer nanoseconds must take the same decisions (replay == live run).
TIME_EPS = 1e-6


class Polygon:
    """A simple polygon [V, 2] with its edges and bounding box precomputed (it is tested
    against every scan, so the per-call work is only the crossing test)."""

    def __init__(self, vertices) -> None:
        v = np.asarray(vertices, np.float64).reshape(-1, 2)
        self.vertices = v
        nxt = np.roll(v, -1, axis=0)
        self.x0, self.y0 = v[:, 0][None], v[:, 1][None]  # [1, V]
        self.y1 = nxt[:, 1][None]
        dy = nxt[:, 1] - v[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            self.slope = np.where(dy != 0, (nxt[:, 0] - v[:, 0]) / dy, 0.0)[None]
        self.lo, self.hi = v.min(axis=0), v.max(axis=0)
        self.radius = float(np.hypot(v[:, 0], v[:, 1]).max())

    def contains(self, points: np.ndarray) -> np.ndarray:
        """bool [N]: which of ``points`` [N, 2] lie inside (crossing rule)."""
        out = np.zeros(points.shape[0], bool)
        box = np.flatnonzero(
            (points[:, 0] >= self.lo[0]) & (points[:, 0] <= self.hi[0])
            & (points[:, 1] >= self.lo[1]) & (points[:, 1] <= self.hi[1])
        )  # fmt: skip
        if box.size == 0:
            return out
        x, y = points[box, 0][:, None], points[box, 1][:, None]  # [n, 1]
        crosses = (self.y0 > y) != (self.y1 > y)
        xi = self.x0 + (y - self.y0) * self.slope
        out[box] = np.count_nonzero(crosses & (x < xi), axis=1) % 2 == 1
        return out

    def count(self, points: np.ndarray) -> int:
        """How many of ``points`` lie inside."""
        return int(np.count_nonzero(self.contains(points)))


def points_in_polygon(points: np.ndarray, polygon) -> np.ndarray:
    """bool [N]: which of ``points`` [N, 2] lie inside ``polygon`` ([V, 2] or a
    :class:`Polygon`; any simple polygon, convex or not)."""
    poly = polygon if isinstance(polygon, Polygon) else Polygon(polygon)
    return poly.contains(np.asarray(points, np.float64).reshape(-1, 2))


def scan_to_points(
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    extrinsic=None,
) -> np.ndarray:
    """Valid returns of a planar scan as base-frame points [N, 2].

    A return is valid when finite and inside [range_min, range_max) (a beam at range_max
    saw nothing). ``extrinsic``: the LiDAR's pose in the base frame (x, y, yaw used).
    """
    r = np.asarray(ranges, np.float64)
    a = angle_min + angle_increment * np.arange(r.size)
    ok = np.isfinite(r) & (r >= range_min) & (r < range_max)
    r, a = r[ok], a[ok]
    pts = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    return _to_base(pts, extrinsic)


def cloud_to_points(
    points: np.ndarray,
    extrinsic=None,
    min_range: float = 0.0,
    min_height: float = -np.inf,
    max_height: float = np.inf,
) -> np.ndarray:
    """Finite points [N, 3] of a LiDAR cloud as base-frame points [N, 2].

    Points whose height above the base (z plus the LiDAR's mounting height; roll and
    pitch are taken as zero) lies outside [min_height, max_height] are dropped: the ground
    and overhangs are no obstacles.
    """
    p = np.asarray(points, np.float64).reshape(-1, 3)
    x, y, z = p[:, 0], p[:, 1], p[:, 2] + (extrinsic.z if extrinsic is not None else 0.0)
    with np.errstate(invalid="ignore"):  # NaN compares False: dropped with the rest
        keep = (z >= min_height) & (z <= max_height) & (x * x + y * y >= min_range * min_range)
    keep &= np.isfinite(x) & np.isfinite(y) & np.isfinite(z)  # inf passes the tests above
    return _to_base(p[keep, :2], extrinsic)


def cloud_to_base(points: np.ndarray, extrinsic=None) -> np.ndarray:
    """LiDAR points [N, 3] in the base frame [N, 3]: x, y by the extrinsic's translation and
    yaw, z plus its mounting height (roll and pitch taken as zero, as above)."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    out = np.empty_like(p)
    out[:, :2] = _to_base(p[:, :2], extrinsic)
    out[:, 2] = p[:, 2] + (extrinsic.z if extrinsic is not None else 0.0)
    return out


def _to_base(pts: np.ndarray, ext) -> np.ndarray:
    if ext is None or (ext.x == 0 and ext.y == 0 and ext.yaw == 0):
        return pts
    c, s = math.cos(ext.yaw), math.sin(ext.yaw)
    return np.stack(
        [ext.x + c * pts[:, 0] - s * pts[:, 1], ext.y + s * pts[:, 0] + c * pts[:, 1]], axis=1
    )


def approach_ratio(points: np.ndarray, footprint, v: float, w: float, zone: Zone):
    """Nav2's approach: the first contact time of the footprint moved along (v, w).

    All sampled poses t = 0, dt, ..., time_before_collision are tested at once; only the
    points the footprint can reach in that time (within |v| t_max of its outline) count.

    :returns: the factor t / time_before_collision in [0, 1), or 1.0 when no contact.
    """
    if points.shape[0] < zone.min_points or (v == 0.0 and w == 0.0):
        return 1.0
    fp = footprint if isinstance(footprint, Polygon) else Polygon(footprint)
    dt, horizon = zone.simulation_time_step, zone.time_before_collision
    reach = abs(v) * horizon + fp.radius
    pts = points[np.hypot(points[:, 0], points[:, 1]) <= reach]
    if pts.shape[0] < zone.min_points:
        return 1.0
    n = int(math.floor(horizon / dt + 1e-9))
    ts = dt * np.arange(n + 1)  # [S], from t = 0 (Nav2: a contact now is ratio 0)
    th = w * ts
    if abs(w) > 1e-9:
        px, py = v / w * np.sin(th), v / w * (1.0 - np.cos(th))
    else:
        px, py = v * ts, np.zeros_like(ts)
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]  # [S, 1]
    dx, dy = pts[None, :, 0] - px[:, None], pts[None, :, 1] - py[:, None]  # [S, N]
    moved = np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)  # [S, N, 2] moved robot frame
    inside = fp.contains(moved.reshape(-1, 2)).reshape(ts.size, -1)
    hit = np.flatnonzero(np.count_nonzero(inside, axis=1) >= zone.min_points)
    return float(ts[hit[0]] / horizon) if hit.size else 1.0


@dataclass
class SafetyResult:
    """The layer's output for one command."""

    v: float
    w: float
    action: str  #: "none", "stop", "slowdown", "limit", "approach", "hold", "stale", "nonfinite"
    zone: str = ""  #: the zone that decided ("" when none)


class SafetyLayer:
    """Stop / slowdown / limit / approach zones on the newest LiDAR points (see module doc).

    :param robot: the robot description (zones, footprint, timeouts, angular scale).
    """

    def __init__(self, robot: RobotConfig) -> None:
        self.cfg = robot.safety
        self.angular_scale = robot.limits.angular_scale
        self.footprint = Polygon(robot.footprint)
        self.zones = [(z, Polygon(z.polygon) if z.polygon else None) for z in self.cfg.zones]
        self.points: np.ndarray | None = None
        self.points_stamp = -math.inf
        self.stop_until = -math.inf

    def reset(self) -> None:
        """Forget the points and any stop hold."""
        self.points, self.points_stamp, self.stop_until = None, -math.inf, -math.inf

    def update_points(self, stamp: float, points: np.ndarray) -> None:
        """The newest base-frame points [N, 2] of the source, taken at ``stamp`` [s]."""
        self.points = np.asarray(points, np.float64).reshape(-1, 2)
        self.points_stamp = float(stamp)

    def _stop(self, now: float, action: str, zone: str = "") -> SafetyResult:
        self.stop_until = now + self.cfg.stop_hold_s
        return SafetyResult(0.0, 0.0, action, zone)

    def filter(self, now: float, v: float, w: float) -> SafetyResult:
        """The safe command for the command (v, w) at time ``now``."""
        if not self.cfg.enabled:
            return SafetyResult(v, w * self.angular_scale, "none")
        if not (math.isfinite(v) and math.isfinite(w)):
            return self._stop(now, "nonfinite")
        if self.points is None or now - self.points_stamp > self.cfg.source_timeout_s + TIME_EPS:
            return self._stop(now, "stale")
        pts = self.points
        best = SafetyResult(v, w, "none")
        for zone, poly in self.zones:
            if zone.type == "approach":
                r = approach_ratio(pts, self.footprint if poly is None else poly, v, w, zone)
                if r < 1.0:
                    cand = SafetyResult(v * r, w * r, "approach", zone.name)
                else:
                    continue
            else:
                if poly.count(pts) < zone.min_points:
                    continue
                if zone.type == "stop":
                    return self._stop(now, "stop", zone.name)
                if zone.type == "slowdown":
                    cand = SafetyResult(
                        v * zone.slowdown_ratio, w * zone.slowdown_ratio, "slowdown", zone.name
                    )
                else:
                    lv, lw = zone.linear_limit, zone.angular_limit
                    cand = SafetyResult(
                        float(np.clip(v, -lv, lv)), float(np.clip(w, -lw, lw)), "limit", zone.name
                    )
            if (abs(cand.v), abs(cand.w)) < (abs(best.v), abs(best.w)):
                best = cand
        if best.v == 0.0 and best.w == 0.0 and best.action == "approach":
            return self._stop(now, "approach", best.zone)
        if now < self.stop_until - TIME_EPS:
            return SafetyResult(0.0, 0.0, "hold")
        return SafetyResult(best.v, best.w * self.angular_scale, best.action, best.zone)
