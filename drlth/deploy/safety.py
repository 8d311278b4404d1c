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


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """bool [N]: which of ``points`` [N, 2] lie inside ``polygon`` [V, 2] (crossing rule;
    any simple polygon, convex or not)."""
    x, y = points[:, 0][:, None], points[:, 1][:, None]  # [N, 1]
    x0, y0 = polygon[:, 0][None], polygon[:, 1][None]  # [1, V]
    x1, y1 = np.roll(polygon[:, 0], -1)[None], np.roll(polygon[:, 1], -1)[None]
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    inside = crosses & (x < xi)
    return np.count_nonzero(inside, axis=1) % 2 == 1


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


def cloud_to_points(points: np.ndarray, extrinsic=None, min_range: float = 0.0) -> np.ndarray:
    """Finite points [N, 3] of a LiDAR cloud as base-frame points [N, 2] (z dropped)."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    p = p[np.hypot(p[:, 0], p[:, 1]) >= min_range]
    return _to_base(p[:, :2], extrinsic)


def _to_base(pts: np.ndarray, ext) -> np.ndarray:
    if ext is None or (ext.x == 0 and ext.y == 0 and ext.yaw == 0):
        return pts
    c, s = math.cos(ext.yaw), math.sin(ext.yaw)
    return np.stack(
        [ext.x + c * pts[:, 0] - s * pts[:, 1], ext.y + s * pts[:, 0] + c * pts[:, 1]], axis=1
    )


def approach_ratio(points: np.ndarray, footprint: np.ndarray, v: float, w: float, zone: Zone):
    """Nav2's approach: the first contact time of the footprint moved along (v, w).

    :returns: the factor t / time_before_collision in [0, 1), or 1.0 when no contact.
    """
    if points.shape[0] < zone.min_points or (v == 0.0 and w == 0.0):
        return 1.0
    dt, horizon = zone.simulation_time_step, zone.time_before_collision
    n = int(math.floor(horizon / dt + 1e-9))
    for i in range(n + 1):  # Nav2 starts at t = 0: a contact now is ratio 0
        t = i * dt
        th = w * t
        if abs(w) > 1e-9:
            px, py = v / w * math.sin(th), v / w * (1.0 - math.cos(th))
        else:
            px, py = v * t, 0.0
        # points in the frame of the moved robot
        c, s = math.cos(th), math.sin(th)
        dx, dy = points[:, 0] - px, points[:, 1] - py
        moved = np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)
        if np.count_nonzero(points_in_polygon(moved, footprint)) >= zone.min_points:
            return t / horizon
    return 1.0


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
        self.footprint = np.asarray(robot.footprint, np.float64)
        self.zones = [
            (z, np.asarray(z.polygon, np.float64) if z.polygon else None) for z in self.cfg.zones
        ]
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
        if self.points is None or now - self.points_stamp > self.cfg.source_timeout_s:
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
                if np.count_nonzero(points_in_polygon(pts, poly)) < zone.min_points:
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
        if now < self.stop_until:
            return SafetyResult(0.0, 0.0, "hold")
        return SafetyResult(best.v, best.w * self.angular_scale, best.action, best.zone)
