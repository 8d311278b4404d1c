"""A seeded SHA-256 of the raw sensors' frames: one hash per case, to show that a
refactoring of the raw camera and LiDAR kernels changes no result bit.

Each case builds a seeded Task 2 :class:`~drlth.sim.world.World` of a town, resets its
envs with seeded generators and steps it ``--steps`` times with seeded actions; after the
reset and after every step it renders the raw sensors of every env with a
:class:`~drlth.sim.sensors.raw.RawSensorRig` on the world (``from_world``), the envs'
weather codes cycling sunny, night, fog, rain (so every weather branch of the camera and
the LiDAR runs in every case). Besides the world's own primitives, a few slots of each
class (pedestrians, cyclists, vehicles, parked cars, barriers) are moved to seeded spots
around each robot, most of them ahead within the camera's view, so that every render
shades agents and their tops and the LiDAR splats them. The hash covers, at every render,
the RGB, label and semantic images, the LiDAR points and the point labels (dtype, shape
and bytes).

The cases reach ``render_batch`` (the Numba threads) and ``render_serial``, the camera and
the LiDAR together and each alone, the default image and a larger one with more occluder
rays, and a LiDAR without range noise (its exact-ground branch).

Usage::

    python tools/raw_hash.py                 # every case
    python tools/raw_hash.py --steps 4 --case Town07-serial

Run it before and after a change: the printed lines must be identical.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time

import numpy as np

#: label -> (town, render keyword arguments, RawSensorConfig overrides, weather codes or
#: None for the cycle sunny, night, fog, rain over the envs).
CASES: dict[str, tuple[str, dict, dict, tuple | None]] = {
    "Town02-batch": ("Town02", {"parallel": True}, {}, None),
    "Town02-serial": ("Town02", {"parallel": False}, {}, None),
    "Town07-batch": ("Town07", {"parallel": True}, {}, None),
    "Town07-serial": ("Town07", {"parallel": False}, {}, None),
    "Town02-camera-only": ("Town02", {"lidar": False}, {}, None),
    "Town07-lidar-only": ("Town07", {"camera": False}, {}, None),
    "Town07-night": ("Town07", {}, {}, (1, 1, 1, 1)),
    "Town02-128x96-no-range-noise": (
        "Town02",
        {"parallel": False},
        {
            "camera": {"width": 128, "height": 96, "occluder_rays": 300},
            "lidar": {"range_noise": 0.0},
        },
        None,
    ),
}


def _config(overrides: dict):
    from drlth.sim.sensors.raw import RawCameraConfig, RawLidarConfig, RawSensorConfig

    return RawSensorConfig(
        camera=RawCameraConfig(**overrides.get("camera", {})),
        lidar=RawLidarConfig(**overrides.get("lidar", {})),
    )


def _feed(h, frames) -> None:
    for name, a in zip(frames._fields, frames):
        a = np.ascontiguousarray(a)
        h.update(name.encode() + a.dtype.str.encode() + repr(a.shape).encode())
        h.update(a.tobytes())


def _agents_around(world, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Copies of the world's discs and boxes with a few slots of each class moved to seeded
    spots around each robot (module docstring)."""
    sc = world.scenario
    discs = world.discs.copy()
    boxes = world.boxes.copy()
    pose = world.robot_pose
    peds = list(range(min(3, sc.pedestrians)))
    cycs = list(range(sc.pedestrians, sc.pedestrians + min(2, sc.cyclists)))
    vehs = list(range(min(2, sc.vehicles)))
    parked = list(range(sc.vehicles, sc.vehicles + min(1, sc.parked_cars)))
    first_barrier = sc.vehicles + sc.parked_cars
    barriers = list(range(first_barrier, first_barrier + min(1, sc.barriers)))

    def spot(e: int, k: int, near: float, far: float) -> tuple[float, float]:
        # the second agent of a class anywhere around, the others ahead
        d = rng.uniform(near, far)
        a = rng.uniform(-np.pi, np.pi) if k == 1 else rng.uniform(-0.6, 0.6)
        x, y, yaw = pose[e]
        return x + d * np.cos(yaw + a), y + d * np.sin(yaw + a)

    for e in range(pose.shape[0]):
        for k, i in enumerate(peds + cycs):
            x, y = spot(e, k, 2.0, 9.0)
            cyclist = i >= sc.pedestrians
            h = 1.8 if cyclist else rng.uniform(1.5, 1.9)
            discs[e, i] = (x, y, 0.45 if cyclist else 0.3, h)
        for k, j in enumerate(vehs + parked + barriers):
            x, y = spot(e, k, 5.0, 14.0)
            barrier = j >= first_barrier
            hl, hw, h = (1.0, 0.2, 1.0) if barrier else (2.2, 0.9, rng.uniform(1.4, 1.9))
            boxes[e, j] = (x, y, rng.uniform(-np.pi, np.pi), hl, hw, h)
    return discs, boxes


def frames_hash(
    town: str, render: dict, overrides: dict, codes, steps: int, num_envs: int, seed: int
) -> str:
    """Hex SHA-256 of a seeded world's raw frames (module docstring)."""
    from drlth.sim.scenario import task_scenario
    from drlth.sim.sensors.raw import RawSensorRig
    from drlth.sim.world import World

    world = World(task_scenario(town, 2), num_envs)
    for e in range(num_envs):
        world.reset_env(e, np.random.default_rng(seed + e))
    rig = RawSensorRig.from_world(world, _config(overrides))
    if codes is None:
        weather = np.arange(num_envs, dtype=np.int64) % 4
    else:
        weather = np.resize(np.asarray(codes, np.int64), num_envs)
    rng = np.random.default_rng(seed)
    h = hashlib.sha256()
    out = rig.allocate(num_envs)
    for t in range(steps + 1):
        if t:
            act = rng.uniform([0.3, -0.6], [1.8, 0.6], size=(num_envs, 2)).astype(np.float32)
            world.step(act)
        w = world
        discs, boxes = _agents_around(w, rng)
        # a fresh buffer set on even renders, the same one (written in place) on odd ones
        f = rig.render(
            w.robot_pose, discs, boxes, weather, w.seed, w.steps,
            None if t % 2 == 0 else out, **render,
        )  # fmt: skip
        _feed(h, f)
    return h.hexdigest()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=6)
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--seed", type=int, default=1234)
    p.add_argument("--case", action="append", choices=sorted(CASES), help="(repeatable)")
    p.add_argument("--times", action="store_true", help="also print seconds per case (stderr)")
    args = p.parse_args(argv)
    for label in args.case or list(CASES):
        town, render, overrides, codes = CASES[label]
        t0 = time.perf_counter()
        digest = frames_hash(town, render, overrides, codes, args.steps, args.num_envs, args.seed)
        print(f"{digest}  {label}", flush=True)
        if args.times:
            print(f"{label}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
