"""Tiny synthetic datasets in the Cityscapes and SemanticKITTI formats, written by the tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drlth.perception.data import CameraFrame, CityscapesWriter, LidarFrame, SemanticKittiWriter

WEATHERS = ("sunny", "fog")
# labelId -> mean colour: road grey, sidewalk light brown, building red, sky blue, car dark
COLOURS = {
    7: (90, 90, 90),
    8: (190, 160, 120),
    11: (150, 40, 30),
    23: (70, 130, 220),
    26: (20, 20, 30),
}


def camera_frame(rng: np.random.Generator, h: int, w: int, weather: str) -> CameraFrame:
    """A street-like frame: sky, buildings, a sidewalk band and the road below a random
    horizon, a car on the road; colours with noise."""
    label = np.full((h, w), 23, np.uint8)
    horizon = int(rng.integers(h // 4, h // 2))
    label[horizon // 2 : horizon] = 11
    side = int(rng.integers(horizon, horizon + h // 6))
    label[horizon:side] = 8
    label[side:] = 7
    cx, cw = int(rng.integers(0, w - w // 4)), w // 4
    label[side : side + h // 8, cx : cx + cw] = 26
    rgb = np.zeros((h, w, 3), np.float64)
    for k, c in COLOURS.items():
        rgb[label == k] = c
    rgb += rng.normal(0, 12, rgb.shape)
    if weather == "fog":
        rgb = 0.6 * rgb + 0.4 * 200
    return CameraFrame(np.clip(rgb, 0, 255).astype(np.uint8), label, "Town02", weather)


def write_cityscapes(
    root: Path, n: int, h: int = 32, w: int = 32, split: str = "train", seed: int = 0
) -> Path:
    """``n`` frames of ``h`` x ``w`` in ``root`` (two cities, weathers alternating)."""
    rng = np.random.default_rng(seed)
    with CityscapesWriter(root, split) as wr:
        for k in range(n):
            city = "Town02" if k % 2 == 0 else "Town01"
            wr.write(camera_frame(rng, h, w, WEATHERS[k % 2]), city, 0, k)
    return root


def lidar_frame(rng: np.random.Generator, n: int = 400, bev: bool = False) -> LidarFrame:
    """Road points (z = -1.7 m) in a band |y| < 4 m, sidewalk points outside it, and a few
    obstacle columns (z up to 1.5 m)."""
    x = rng.uniform(-14, 14, n)
    y = rng.uniform(-14, 14, n)
    z = np.full(n, -1.7)
    sem = np.where(np.abs(y) < 4, 40, 48).astype(np.uint32)
    obst = rng.random(n) < 0.1
    z[obst] = rng.uniform(-1.5, 1.5, int(obst.sum()))
    sem[obst] = 10
    pts = np.stack([x, y, z, rng.uniform(0, 1, n)], axis=1).astype(np.float32)
    m = None
    if bev:
        size, cell = 64, 30 / 64
        ys = (size / 2 - 0.5 - np.arange(size)) * cell
        m = np.repeat((np.abs(ys) < 4).astype(np.uint8)[None], size, axis=0)
    return LidarFrame(pts, sem, m, "Town02", WEATHERS[int(rng.integers(2))])


def write_kitti(root: Path, n: int, seq: int = 0, seed: int = 0, bev: bool = True) -> Path:
    """``n`` scans of sequence ``seq`` in ``root``."""
    rng = np.random.default_rng(seed)
    with SemanticKittiWriter(root) as wr:
        for k in range(n):
            wr.write(lidar_frame(rng, bev=bev), seq, k)
    return root
