"""Learned perception on the robot: camera images and LiDAR clouds -> the policy's masks.

The exported networks of :mod:`drlth.perception` (``drlth perception export``) run in ONNX
Runtime at batch 1, with no torch:

* **ERFNet** (``policy.erfnet``): an RGB image ``[H, W, 3]`` uint8 becomes the FPV mask
  ``[84, 84]`` uint8, 1 where the arg-max class is 1 (traversable). An image of another
  size than the network's input is resized first by nearest-neighbour sampling (pixel
  centres); the camera must still have the FPV's field of view and pose (the robot YAML's
  camera extrinsic; docs/DEPLOYMENT.md).
* **The BEV network** (``policy.bevnet``): LiDAR points in the base frame ``[N, 3]`` (x
  forward, y left, z up [m]), plus the intensity when the network takes a fourth feature,
  become the BEV map ``[64, 64]`` uint8, 1 where the logit is positive.

Bad inputs raise ``ValueError`` with the reason (the Navigator turns it into a fault on the
source); the networks' outputs are checked to be finite.
"""

from __future__ import annotations

import numpy as np

from drlth.envs.perception import BevnetMasks, ErfnetMasks


def resize_nearest(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """``image`` [H, W, ...] resampled to [height, width, ...] at the pixel centres (nearest)."""
    h, w = image.shape[:2]
    if (h, w) == (height, width):
        return image
    rows = np.minimum(((np.arange(height) + 0.5) * h / height).astype(np.int64), h - 1)
    cols = np.minimum(((np.arange(width) + 0.5) * w / width).astype(np.int64), w - 1)
    return image[rows[:, None], cols[None, :]]


class OnnxErfnet:
    """ERFNet in ONNX Runtime: RGB image -> FPV mask (see the module docstring); the
    environments' batched :class:`~drlth.envs.perception.ErfnetMasks` at batch 1.

    :param path: the ``.onnx`` file (or its bytes) of ``drlth perception export``.
    """

    def __init__(self, path, threads: int = 1, providers=("CPUExecutionProvider",)) -> None:
        self.net = ErfnetMasks(path, threads, providers)
        self.height, self.width = self.net.height, self.net.width

    def __call__(self, image: np.ndarray) -> np.ndarray:
        """:param image: [H, W, 3] uint8 RGB. :returns: [height, width] uint8 0/1."""
        a = np.asarray(image)
        if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] < 1 or a.shape[1] < 1:
            raise ValueError(f"camera image must be [H, W, 3], got shape {a.shape}")
        if a.dtype != np.uint8:
            raise ValueError(f"camera image must be uint8 RGB, got dtype {a.dtype}")
        return self.net(resize_nearest(a, self.height, self.width)[None])[0]


class OnnxBevnet:
    """The BEV network in ONNX Runtime: points in the base frame -> BEV map; the
    environments' batched :class:`~drlth.envs.perception.BevnetMasks` at batch 1.

    :param path: the ``.onnx`` file (or its bytes) of ``drlth perception export``.
    """

    def __init__(self, path, threads: int = 1, providers=("CPUExecutionProvider",)) -> None:
        self.net = BevnetMasks(path, threads, providers)
        self.features = self.net.features

    def __call__(self, points: np.ndarray, intensity: np.ndarray | None = None) -> np.ndarray:
        """:param points: [N, 3] base frame [m]. :param intensity: [N] or None (zeros).
        :returns: [S, S] uint8 0/1."""
        p = np.asarray(points, np.float32)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"points must be [N, 3], got shape {p.shape}")
        if intensity is not None:
            i = np.asarray(intensity, np.float32).reshape(-1)
            if len(i) != len(p) or not np.isfinite(i).all():
                raise ValueError("intensity must be [N] finite values, one per point")
            p = np.concatenate([p, i[:, None]], axis=1)
        return self.net([p])[0]
