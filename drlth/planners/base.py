"""Shared pieces of the classical planners: action clipping, observation decoding.

The action bounds, the footprint and the LiDAR range are the env's
(:mod:`drlth.envs.robot`, from ``WorldConfig`` and ``SensorConfig``).

Planners read observation keys only (ARCHITECTURE.md "Environment"):

* ``goal (3,)``: (distance [m], cos bearing, sin bearing) of the subgoal in the
  robot frame (x forward, y left);
* ``velocity (2,)``: the robot's (v [m/s], w [rad/s]);
* ``ranges (360,)``: LiDAR ranges [m], beam 0 straight ahead, counter-clockwise;
* ``agents (32, 7)``: px, py, vx, vy, radius, class, valid in the robot frame.
  *Assumption*: (vx, vy) is the agent's own (world) velocity expressed in the
  robot-frame axes, not the velocity relative to the robot.
"""

from __future__ import annotations

import numpy as np

from drlth.envs.robot import LIDAR_RANGE_M, V_MAX, V_MIN, W_MAX, W_MIN
from drlth.errors import SensorDataError


def clip_action(v: float, w: float) -> np.ndarray:
    """(v, w) clipped to the action bounds, as float32 (2,); NaN becomes a stop."""
    if not (np.isfinite(v) and np.isfinite(w)):
        return np.zeros(2, dtype=np.float32)
    return np.array([min(max(v, V_MIN), V_MAX), min(max(w, W_MIN), W_MAX)], dtype=np.float32)


def require(obs: dict, keys: tuple[str, ...], who: str) -> None:
    """Raise :class:`SensorDataError` when an observation key is missing."""
    for k in keys:
        if k not in obs:
            raise SensorDataError(
                f"{who} needs observation key {k!r}; the env gave {sorted(obs)}. "
                f"Create the env with the optional keys enabled."
            )


def goal_xy(obs: dict) -> np.ndarray:
    """Subgoal position (x, y) [m] in the robot frame, from ``obs['goal']``."""
    g = np.asarray(obs["goal"], dtype=np.float64).reshape(-1)
    if g.shape[0] != 3 or not np.all(np.isfinite(g)):
        raise SensorDataError(f"obs['goal'] must be 3 finite numbers, got {g}")
    d, c, s = g
    norm = np.hypot(c, s)
    if norm > 1e-9:
        c, s = c / norm, s / norm
    return np.array([d * c, d * s])


def velocity(obs: dict) -> tuple[float, float]:
    """(v, w) of the robot from ``obs['velocity']``."""
    vel = np.asarray(obs["velocity"], dtype=np.float64).reshape(-1)
    return float(vel[0]), float(vel[1])


def lidar_points(ranges, max_range: float = LIDAR_RANGE_M, stride: int = 1) -> np.ndarray:
    """Hit points [N, 2] in the robot frame from LiDAR ranges (returns >= max_range dropped)."""
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    n = r.shape[0]
    ang = np.arange(n) * (2.0 * np.pi / n)
    keep = np.isfinite(r) & (r < max_range - 1e-3) & (r > 0.0)
    keep[np.arange(n) % stride != 0] = False
    return np.column_stack([r[keep] * np.cos(ang[keep]), r[keep] * np.sin(ang[keep])])


def valid_agents(agents) -> np.ndarray:
    """Rows of ``obs['agents']`` with valid == 1, shape [M, 7]."""
    a = np.asarray(agents, dtype=np.float64).reshape(-1, 7)
    return a[a[:, 6] > 0.5]


#: Side of the BEV map [m] (64 cells of 30/64 m, robot centre at the image centre).
BEV_SPAN_M = 30.0
#: Agent classes of ``obs['agents']``.
PEDESTRIAN, CYCLIST, VEHICLE, STATIC = 1, 2, 3, 4
#: Assumed vehicle length / width ratio when expanding a vehicle into discs.
VEHICLE_ASPECT = 2.4
#: Vehicles slower than this [m/s] are left to the LiDAR (their heading is unknown).
VEHICLE_MOVING_MPS = 0.2


def bev_cell_centres(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Robot-frame centres (x forward, y left) [m] of the BEV cells, each [S, S].

    Layout (drlth.sim.sensors.bev): row 0 farthest ahead, column 0 far left;
    cell (i, j) has its centre at ``x = (S/2 - 0.5 - i) c``, ``y = (S/2 - 0.5 - j) c``.
    """
    c = BEV_SPAN_M / size
    idx = (size / 2 - 0.5 - np.arange(size)) * c
    return np.repeat(idx[:, None], size, axis=1), np.repeat(idx[None, :], size, axis=0)


def known_offroad(bev, ranges, min_neighbours: int = 1) -> np.ndarray:
    """Cells the LiDAR saw that are not drivable ground, bool [S, S].

    A BEV cell is 0 when it is not drivable, not seen, or covered by an agent.
    It counts as *known off-road* when it is 0 while its centre is closer than
    the LiDAR return of the beam nearest its azimuth (so it was seen), minus half
    a cell. Isolated cells (fewer than ``min_neighbours`` known off-road cells
    among their 8 neighbours) are dropped as label noise.

    :param bev: uint8 [S, S] or [T, S, S] (the newest frame is used).
    :param ranges: float [R] LiDAR ranges [m], beam 0 ahead, counter-clockwise.
    """
    b = np.asarray(bev)
    if b.ndim == 3:
        b = b[-1]
    if b.ndim != 2 or b.shape[0] != b.shape[1]:
        raise SensorDataError(f"obs['bev'] must be [S, S] or [T, S, S], got {np.shape(bev)}")
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    size = b.shape[0]
    x, y = bev_cell_centres(size)
    n = r.shape[0]
    beam = np.rint(np.arctan2(y, x) / (2.0 * np.pi / n)).astype(np.int64) % n
    seen = np.hypot(x, y) < r[beam] - 0.5 * BEV_SPAN_M / size
    off = (b == 0) & seen
    if min_neighbours > 0:
        p = np.pad(off, 1).astype(np.int32)
        nb = sum(
            p[1 + di : 1 + di + size, 1 + dj : 1 + dj + size]
            for di in (-1, 0, 1)
            for dj in (-1, 0, 1)
            if di or dj
        )
        off &= nb >= min_neighbours
    return off


def offroad_points(off: np.ndarray) -> np.ndarray:
    """Robot-frame centres [N, 2] [m] of the cells of a :func:`known_offroad` mask."""
    x, y = bev_cell_centres(off.shape[0])
    return np.column_stack([x[off], y[off]])


def moving_discs(agents, vehicle_discs: int = 4) -> np.ndarray:
    """Moving obstacles as discs [M, 6]: px, py, vx, vy, radius, class (robot frame).

    Static obstacles (class 4) and stopped vehicles are dropped: the LiDAR gives
    their exact outline. A moving vehicle, reported as one disc of its
    half-diagonal ``r``, is expanded into ``vehicle_discs`` discs along its
    velocity (half-length ``r cos(a)``, half-width ``r sin(a)``,
    ``tan(a) = 1 / VEHICLE_ASPECT``), each of radius 1.1 half-widths.
    Pedestrians and cyclists stay single discs.
    """
    a = valid_agents(agents)
    out = []
    for row in a:
        px, py, vx, vy, rad, cls = row[:6]
        cls = int(round(cls))
        if cls == STATIC:
            continue
        if cls == VEHICLE:
            speed = float(np.hypot(vx, vy))
            if speed < VEHICLE_MOVING_MPS:
                continue
            ang = np.arctan(1.0 / VEHICLE_ASPECT)
            hl, hw = rad * np.cos(ang), rad * np.sin(ang)
            ux, uy = vx / speed, vy / speed
            for s in np.linspace(-(hl - hw), hl - hw, vehicle_discs):
                out.append((px + s * ux, py + s * uy, vx, vy, 1.1 * hw, cls))
            continue
        out.append((px, py, vx, vy, rad, cls))
    return np.asarray(out, dtype=np.float64).reshape(-1, 6)
