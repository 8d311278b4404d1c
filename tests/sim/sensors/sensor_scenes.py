"""Random and hand-built scenes shared by the sensor tests."""

from __future__ import annotations

import numpy as np

from drlth.sim.sensors import SensorConfig, SensorRig

ORIGIN = np.array([-20.0, -20.0])
RES = 0.25
SHAPE = (160, 160)  # 40 m x 40 m around the world origin


def random_map(rng: np.random.Generator, occluders: bool = True):
    """Drivable blobs (upsampled coarse noise) and occluder blocks in the rest."""
    coarse = rng.random((20, 20)) < 0.6
    drivable = np.kron(coarse, np.ones((8, 8), bool))
    occ = np.zeros(SHAPE, np.uint8)
    if occluders:
        blocks = (rng.random((40, 40)) < 0.15).repeat(4, 0).repeat(4, 1)
        occ = (blocks & ~drivable).astype(np.uint8)
    return drivable, occ


def random_agents(rng: np.random.Generator, nd: int = 30, nb: int = 6, spread: float = 16.0):
    discs = np.zeros((nd, 4), np.float32)
    discs[:, :2] = rng.uniform(-spread, spread, (nd, 2))
    discs[:, 2] = rng.uniform(0.2, 0.6, nd)
    discs[:, 3] = rng.uniform(0.5, 2.0, nd)
    discs[rng.random(nd) < 0.2, 2] = 0.0  # empty slots
    boxes = np.zeros((nb, 6), np.float32)
    boxes[:, :2] = rng.uniform(-spread, spread, (nb, 2))
    boxes[:, 2] = rng.uniform(-np.pi, np.pi, nb)
    boxes[:, 3] = rng.uniform(0.3, 2.5, nb)
    boxes[:, 4] = rng.uniform(0.2, 1.0, nb)
    boxes[:, 5] = rng.uniform(0.5, 2.0, nb)
    boxes[rng.random(nb) < 0.2, 3] = 0.0
    return discs, boxes


def make_rig(drivable, occluder, config: SensorConfig | None = None) -> SensorRig:
    return SensorRig(config or SensorConfig(), drivable, occluder, ORIGIN, RES)


def observe_one(rig, pose, discs, boxes, weather=0, seed=0, step=0):
    """Observe a single environment; returns (fpv [H, W], bev [S, S], ranges [R])."""
    f, b, r = rig.observe(
        np.asarray(pose, float)[None],
        np.asarray(discs, np.float32)[None],
        np.asarray(boxes, np.float32)[None],
        np.array([weather]),
        np.array([seed], np.uint64),
        np.array([step]),
    )
    return f[0], b[0], r[0]


NO_DISCS = np.zeros((0, 4), np.float32)
NO_BOXES = np.zeros((0, 6), np.float32)
