"""How much of a scenario's crowd a robot on its route meets: the exposure statistics.

A *ghost* robot drives the episode's route at a constant speed (default 1.5 m/s, about
what the planners average on Task 1) and ignores everything; the world runs as usual,
pedestrians see and avoid it. At each control step, a pedestrian is inside the
*corridor* when its centre lies 0-10 m ahead of the robot and within the robot's half
width plus 0.5 m plus its radius of the robot's axis. An *entry* is a pedestrian that
is inside now and was not at the previous step (those inside at the start count once).

Reported per scenario (``drlth sim info --json`` adds them as ``exposure``):

- ``entries_per_100m``: corridor entries per 100 m of route, all episodes pooled;
- ``near_route_share``: share of pedestrian-steps within 6 m of the robot's route
  polyline (the first build's road crowd had about 70 %);
- ``on_road_share``: share of pedestrian-steps on road cells outside the crosswalks
  (walk level 4, :mod:`drlth.sim.walkers`).

Torch-free, like the rest of :mod:`drlth.sim`.
"""

from __future__ import annotations

import math

import numpy as np

from drlth.sim.scenario import ScenarioConfig
from drlth.sim.walkers import WALK_ROAD

CORRIDOR_LENGTH_M = 10.0
CORRIDOR_MARGIN_M = 0.5
NEAR_ROUTE_M = 6.0


def _pose_at(route, cum: np.ndarray, s: float) -> tuple[float, float, float]:
    """Pose at arc length ``s`` of the route (``cum``: arc length of its points)."""
    pts = route.points
    s = min(max(s, 0.0), float(cum[-1]))
    x = float(np.interp(s, cum, pts[:, 0]))
    y = float(np.interp(s, cum, pts[:, 1]))
    k = int(min(np.searchsorted(cum, s, side="right") - 1, len(route.yaw) - 1))
    return x, y, float(route.yaw[max(k, 0)])


def _route_distance(route_pts: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Distance [N] from points p [N, 2] to the polyline route_pts [P, 2]."""
    a = route_pts[:-1][None]  # [1, S, 2]
    b = route_pts[1:][None]
    d = b - a
    ap = p[:, None, :] - a
    t = np.clip((ap * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-12), 0.0, 1.0)
    q = a + t[..., None] * d
    return np.sqrt(((p[:, None, :] - q) ** 2).sum(-1)).min(axis=1)


def measure_exposure(
    scenario: ScenarioConfig,
    seeds: list[int],
    speed: float = 1.5,
    world_config=None,
) -> dict:
    """The exposure statistics (module docstring) over one episode per seed.

    :param scenario: the scenario to measure.
    :param seeds: episode seeds (each lays out one episode).
    :param speed: the ghost robot's speed along the route [m/s].
    """
    from drlth.sim.world import World, WorldConfig

    if not speed > 0:
        raise ValueError("speed must be positive")
    cfg = world_config or WorldConfig(actuator="ideal")
    world = World(scenario, 1, cfg)
    half = 0.5 * cfg.robot_width + CORRIDOR_MARGIN_M
    entries = 0
    length = 0.0
    near = 0
    on_road = 0
    steps = 0
    levels = world.walkable
    ny, nx = levels.shape
    for seed in seeds:
        world.reset_env(0, np.random.default_rng(int(seed)))
        route = world.routes[0]
        length += route.length
        inside_prev = np.zeros(scenario.pedestrians, bool)
        n_steps = int(math.ceil(route.length / (speed * cfg.control_dt)))
        route_pts = np.asarray(route.points, np.float64)
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route_pts, axis=0), axis=1))])
        for k in range(n_steps + 1):
            x, y, yaw = _pose_at(route, cum, k * speed * cfg.control_dt)
            world.robot_pose[0] = (x, y, yaw)
            world.robot_v[0] = speed
            world.robot_w[0] = 0.0
            act = world.ped_active[0]
            p = world.ped_pos[0].astype(np.float64)
            r = world.ped_radius[0].astype(np.float64)
            c, s = math.cos(yaw), math.sin(yaw)
            lx = (p[:, 0] - x) * c + (p[:, 1] - y) * s
            ly = -(p[:, 0] - x) * s + (p[:, 1] - y) * c
            inside = act & (lx >= 0.0) & (lx <= CORRIDOR_LENGTH_M) & (np.abs(ly) <= half + r)
            entries += int(np.count_nonzero(inside & ~inside_prev))
            inside_prev = inside
            pa = p[act]
            if len(pa):
                near += int(np.count_nonzero(_route_distance(route_pts, pa) <= NEAR_ROUTE_M))
                col = np.clip(np.floor((pa[:, 0] - world.ox) / world.res).astype(int), 0, nx - 1)
                row = np.clip(np.floor((pa[:, 1] - world.oy) / world.res).astype(int), 0, ny - 1)
                on_road += int(np.count_nonzero(levels[row, col] == WALK_ROAD))
                steps += len(pa)
            world.step(np.array([[speed, 0.0]]))
    return {
        "episodes": len(seeds),
        "speed_m_s": speed,
        "entries_per_100m": 100.0 * entries / length if length > 0 else math.nan,
        "near_route_share": near / steps if steps else math.nan,
        "on_road_share": on_road / steps if steps else math.nan,
    }
