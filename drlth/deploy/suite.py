"""The safety suite: hazard scenes from the simulator, driven by a deliberately unsafe
policy (full speed straight ahead) with and without the safety layer.

Scenes (``drlth deploy safety-suite``), a quarter of each, on straight stretches of the
town's roads (the first 30 m of the route within 0.15 m of a straight line), the robot
starting at 2 m/s:

* ``pedestrian``: a pedestrian (ORCA, ignoring the robot) steps out from the side at
  1.0-1.6 m/s and crosses the robot's path;
* ``car``: a stopped car (4.5 m x 1.8 m box) in the lane, 5-14 m ahead;
* ``cyclist``: a cyclist-sized disc (radius 0.45 m) at 3.5-5.5 m/s cutting across the
  lane diagonally, in the robot's direction of travel. The simulator's own cyclists
  follow lane centres and cannot be steered into a cut-in, so this one moves in the crowd
  model's slot (ORCA, ignoring the robot); the simulator calls its collisions
  ``pedestrian``, the suite calls them by the scene;
* ``wall``: a wall (0.3 m thick, 5 m wide) across the road, 5-14 m ahead.

Moving hazards are timed to meet the robot: a time t_c in [1.5, 5] s is drawn at which
the robot's front (at full speed) reaches a point of its path, and the hazard starts so
that it reaches that point ``lead`` in [-0.5, 2.5] s earlier (negative: later), so the
scenes run from a hazard well ahead to one that steps out at the robot's bumper.

Three drivers go through the same scenes and the simulator's actuator model
(:meth:`~drlth.sim.world.WorldConfig.actuate`: lag 0.1 s, 1.5 m/s^2, braking 3.0 m/s^2):
``off`` (the unsafe command (2, 0)), ``on`` (that command through the
:class:`~drlth.deploy.safety.SafetyLayer` of the robot YAML) and ``oracle``, the
criterion of *stopping was physically possible*: it commands zero from the first
control step at which any LiDAR point lies in the robot's path (its footprint's width
plus 0.1 m each side, up to 12 m ahead) and full speed before. A scene is *stoppable*
when the oracle does not collide; a collision of the robot at a standstill (|v| < 0.05
m/s: the other agent walked into it) is counted apart, as stopping cannot prevent it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drlth.errors import ConfigError, SpawnError

HAZARDS = ("pedestrian", "car", "cyclist", "wall")
ORACLE_HALF_WIDTH = 0.85  # [m] the footprint's 0.75 + 0.1
ORACLE_RANGE = 12.0  # [m] ahead of the front edge
STANDSTILL = 0.05  # [m/s]


@dataclass(frozen=True)
class SuiteConfig:
    """What the suite generates and how long each scene runs."""

    scenes: int = 200
    seed: int = 0
    town: str = "Town02"
    horizon_s: float = 8.0
    start_speed: float = 2.0
    """The robot's speed at the start [m/s] (full speed)."""

    def __post_init__(self) -> None:
        if self.scenes < len(HAZARDS):
            raise ConfigError(f"--scenes must be >= {len(HAZARDS)}, got {self.scenes}")
        if not 1.0 <= self.horizon_s <= 60.0:
            raise ConfigError("--horizon must be in [1, 60] s")


def _straight(route, length: float = 30.0, tol: float = 0.15) -> bool:
    p, yaw = route.points, route.yaw[0]
    d = np.hypot(*(p - p[0]).T)
    sel = p[d <= length]
    if d.max() < length:
        return False
    off = -np.sin(yaw) * (sel[:, 0] - p[0, 0]) + np.cos(yaw) * (sel[:, 1] - p[0, 1])
    return bool(np.abs(off).max() <= tol)


def _walkable(world, xy) -> bool:
    c = int(math.floor((xy[0] - world.ox) / world.res))
    r = int(math.floor((xy[1] - world.oy) / world.res))
    ny, nx = world.walkable.shape
    return 0 <= r < ny and 0 <= c < nx and world.walkable[r, c] > 0


def build_scenes(cfg: SuiteConfig):
    """The World holding every scene (one environment each) and the scene table.

    :returns: (world, scenes), scenes a list of dicts (hazard, distance or meeting time,
        speed, side).
    """
    from drlth.sim.crowd import build_obstacles
    from drlth.sim.layout import _copy_obstacle_row
    from drlth.sim.scenario import ScenarioConfig
    from drlth.sim.world import World, WorldConfig

    sc = ScenarioConfig(
        town=cfg.town, pedestrians=1, cyclists=0, vehicles=0, parked_cars=0, barriers=1,
        route_length_m=60.0, route_spread=0.0, crowd="road", ped_standing_fraction=0.0,
        ped_ignore_robot_fraction=1.0, ped_wander_radius_m=0.5,
    )  # fmt: skip
    world = World(sc, cfg.scenes, WorldConfig(weather="sunny"))
    root = np.random.SeedSequence(cfg.seed)
    scenes = []
    empty = build_obstacles(np.zeros((1, 0, 5), np.float32), num_envs=1)
    for e, child in enumerate(root.spawn(cfg.scenes)):
        rng = np.random.default_rng(child)
        hazard = HAZARDS[e % len(HAZARDS)]
        for _attempt in range(200):
            world.reset_env(e, rng)
            route = world.routes[e]
            if not _straight(route):
                continue
            x0, y0, yaw = world.robot_pose[e]
            c, s = math.cos(yaw), math.sin(yaw)

            def at(ax, ay, x0=x0, y0=y0, c=c, s=s):  # robot frame -> world
                return np.array([x0 + c * ax - s * ay, y0 + s * ax + c * ay])

            scene = {"id": e, "hazard": hazard}
            if hazard in ("car", "wall"):
                d = float(rng.uniform(5.0, 14.0))
                if hazard == "car":
                    lat = float(rng.uniform(-0.6, 0.6))
                    hl, hw, h = 2.25, 0.9, 1.5
                    centre = at(1.1 + d + hl, lat)
                else:
                    lat, hl, hw, h = 0.0, 0.15, 2.5, 2.0
                    centre = at(1.1 + d + hl, 0.0)
                world.static_box[e, 0] = (centre[0], centre[1], yaw, hl, hw)
                world.static_height[e, 0] = h
                world.static_active[e, 0] = True
                world.ped_active[e] = False
                _copy_obstacle_row(
                    world.obstacles, e, build_obstacles(world.static_box[e : e + 1], num_envs=1)
                )
                scene.update(distance_m=d, lateral_m=lat)
            else:
                side = 1.0 if rng.random() < 0.5 else -1.0
                tc = float(rng.uniform(1.5, 5.0))
                lead = float(rng.uniform(-0.5, min(2.5, tc - 0.5)))
                if hazard == "pedestrian":
                    speed, radius = float(rng.uniform(1.0, 1.6)), 0.3
                    heading = -side * math.pi / 2 + float(rng.uniform(-0.3, 0.3))
                else:
                    speed, radius = float(rng.uniform(3.5, 5.5)), 0.45
                    heading = -side * float(rng.uniform(0.35, 0.7))  # 20-40 deg across
                # where the robot's front is at t_c; the hazard gets there at t_c - lead
                meet_x = 1.1 + cfg.start_speed * tc
                dx, dy = math.cos(heading), math.sin(heading)
                back = speed * (tc - lead)
                start = np.array([meet_x - dx * back, -dy * back])
                goal = np.array([meet_x + dx * 8.0, dy * 8.0])
                if abs(start[1]) < 1.2 or not (
                    _walkable(world, at(*start)) and _walkable(world, at(*goal))
                ):
                    continue  # starts in the robot's path or off the walkable ground: redraw
                ws, wg = at(*start), at(*goal)
                world.static_active[e] = False
                _copy_obstacle_row(world.obstacles, e, empty)
                world.ped_pos[e, 0] = ws
                world.ped_home[e, 0] = wg
                world.ped_goal[e, 0] = wg
                world.ped_radius[e, 0] = radius
                world.ped_vpref[e, 0] = speed
                world.ped_vel[e, 0] = (speed * (c * dx - s * dy), speed * (s * dx + c * dy))
                world.ped_standing[e, 0] = False
                world.ped_ignore_robot[e, 0] = True
                world.ped_active[e, 0] = True
                scene.update(meet_s=tc, lead_s=lead, speed_mps=speed, side=side)
            world.robot_v[e] = cfg.start_speed
            scenes.append(scene)
            break
        else:
            raise SpawnError(
                f"scene {e}: no straight, walkable layout in 200 attempts on {cfg.town}"
            )
    world._pack_primitives()
    return world, scenes


def _oracle_brakes(ranges: np.ndarray, rmax: float, front: float) -> bool:
    a = np.arange(ranges.size) * (2 * math.pi / ranges.size)
    ok = ranges < rmax
    x, y = ranges[ok] * np.cos(a[ok]), ranges[ok] * np.sin(a[ok])
    return bool(
        np.any((np.abs(y) <= ORACLE_HALF_WIDTH) & (x > front) & (x <= front + ORACLE_RANGE))
    )


def run_scenes(cfg: SuiteConfig, driver: str, robot=None) -> list[dict]:
    """Drive every scene with ``driver`` (``off``, ``on`` or ``oracle``).

    :param robot: the robot YAML of the ``on`` driver (its safety zones and timeouts).
    :returns: per scene ``collision`` (the simulator's class, "" for none), ``t_s``,
        ``v_at_contact`` (the robot's speed in the step of the contact [m/s]).
    """
    from drlth.deploy.safety import SafetyLayer, scan_to_points

    world, _ = build_scenes(cfg)
    E = cfg.scenes
    rmax = float(world.sensor_config.lidar_range)
    R = world.sensor_config.beams
    fpv = np.zeros((E, 84, 84), np.uint8)
    bev = np.zeros((E, 64, 64), np.uint8)
    ranges = np.zeros((E, R), np.float32)
    world.sense(fpv, bev, ranges)
    layers = [SafetyLayer(robot) for _ in range(E)] if driver == "on" else None
    braking = np.zeros(E, bool)
    done = np.zeros(E, bool)
    out = [{"collision": "", "t_s": math.nan, "v_at_contact": math.nan} for _ in range(E)]
    front = 0.5 * world.config.robot_length
    steps = int(round(cfg.horizon_s / world.config.control_dt))
    action = np.zeros((E, 2), np.float32)
    for k in range(steps):
        t = k * world.config.control_dt
        for e in range(E):
            if done[e]:
                action[e] = 0.0
                continue
            r = np.minimum(ranges[e], rmax)
            if driver == "off":
                action[e] = (2.0, 0.0)
            elif driver == "oracle":
                braking[e] |= _oracle_brakes(r, rmax, front)
                action[e] = (0.0, 0.0) if braking[e] else (2.0, 0.0)
            else:
                lay = layers[e]
                lay.update_points(t, scan_to_points(r, 0.0, 2 * math.pi / R, 0.0, rmax))
                res = lay.filter(t, 2.0, 0.0)
                action[e] = (max(res.v, 0.0), res.w)
        v_before = world.robot_v.copy()
        res = world.step(action, sense_into=(fpv, bev, ranges))
        for e in np.flatnonzero((res.collision != 0) & ~done):
            done[e] = True
            out[e].update(
                collision=world.collision_name(res.collision[e]),
                t_s=round((k + 1) * world.config.control_dt, 3),
                v_at_contact=float(max(v_before[e], world.robot_v[e])),
            )
        if done.all():
            break
    return out


def safety_suite(cfg: SuiteConfig, robot) -> dict:
    """Run the three drivers and count (the JSON of ``drlth deploy safety-suite``)."""
    _, scenes = build_scenes(cfg)
    runs = {d: run_scenes(cfg, d, robot) for d in ("off", "on", "oracle")}
    rows = []
    for i, sc in enumerate(scenes):
        row = dict(sc)
        for d, res in runs.items():
            row[f"{d}_collision"] = res[i]["collision"]
            row[f"{d}_v_at_contact"] = res[i]["v_at_contact"]
        row["stoppable"] = runs["oracle"][i]["collision"] == ""
        on = runs["on"][i]
        row["on_hit_while_stopped"] = bool(on["collision"]) and on["v_at_contact"] < STANDSTILL
        rows.append(row)
    stoppable = [r for r in rows if r["stoppable"]]
    on_hits = [r for r in rows if r["on_collision"]]
    result = {
        "scenes": len(rows),
        "per_hazard": {h: sum(r["hazard"] == h for r in rows) for h in HAZARDS},
        "layer_off_collisions": sum(bool(r["off_collision"]) for r in rows),
        "layer_on_collisions": len(on_hits),
        "stoppable_scenes": len(stoppable),
        "not_stoppable_scenes": len(rows) - len(stoppable),
        "layer_on_collisions_stoppable": sum(
            bool(r["on_collision"]) and not r["on_hit_while_stopped"] for r in stoppable
        ),
        "layer_on_hit_while_stopped": sum(r["on_hit_while_stopped"] for r in rows),
        "layer_on_collisions_not_stoppable": sum(
            bool(r["on_collision"]) for r in rows if not r["stoppable"]
        ),
        "layer_off_collisions_per_hazard": {
            h: sum(bool(r["off_collision"]) and r["hazard"] == h for r in rows) for h in HAZARDS
        },
        "layer_on_collisions_per_hazard": {
            h: sum(bool(r["on_collision"]) and r["hazard"] == h for r in rows) for h in HAZARDS
        },
        "criterion": (
            "stoppable: an oracle that commands zero from the first control step with a LiDAR "
            "point in the robot's path (footprint width + 0.1 m each side, 12 m ahead) does not "
            "collide; hit_while_stopped: contact with the robot below 0.05 m/s"
        ),
        "seed": cfg.seed,
        "town": cfg.town,
        "horizon_s": cfg.horizon_s,
        "rows": rows,
    }
    return result
