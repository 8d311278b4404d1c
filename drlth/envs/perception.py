"""Learned perception in the environments: the policy's masks from the raw sensors.

With ``perception: learned`` in the env config (:class:`~drlth.envs.core.EnvConfig`), every
observation's FPV mask and/or BEV map is the output of an exported network of
:mod:`drlth.perception` (``drlth perception export``) run in ONNX Runtime on the raw sensors
of :mod:`drlth.sim.sensors.raw`, rendered for the same state, batched over the environments
of the VectorEnv:

* **ERFNet** (``learned.erfnet``): the RGB camera image (84x84, the FPV's pose and field of
  view, the episode's weather) -> the FPV mask, 1 where the arg-max class is 1 (traversable);
* **the BEV network** (``learned.bevnet``): the VLP-16-like LiDAR's returns (x, y, z from
  the sensor, intensity; the frame ``drlth data export`` writes, in which the network was
  trained) -> the BEV map, 1 where the logit is positive.

A modality without a network keeps the geometric mask, as on the robot (the Navigator's
``policy.perception: learned``). The geometric sensors still run: the LiDAR ranges
(``extra_obs: [ranges]``) and the agents come from them. The networks are the same classes the
robot runtime (:mod:`drlth.deploy.perception`) runs at batch 1, so a mask in the simulator is
the mask the robot would compute from the same image or cloud.

Torch-free: ONNX Runtime only, imported when a network is opened.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drlth.errors import ConfigError, SensorDataError
from drlth.onnxrt import open_session

#: Values of ``EnvConfig.perception``.
PERCEPTION_MODES = ("geometric", "learned")


@dataclass(frozen=True)
class LearnedPerceptionConfig:
    """The networks of ``perception: learned`` (``learned:`` in the env config)."""

    erfnet: str | None = None
    """ERFNet as ONNX (``drlth perception export``): FPV masks from the camera; None: the
    geometric FPV mask"""
    bevnet: str | None = None
    """the BEV network as ONNX: BEV maps from the LiDAR; None: the geometric BEV map"""
    threads: int = 1
    """ONNX Runtime intra-op threads per network"""

    def __post_init__(self) -> None:
        for name in ("erfnet", "bevnet"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, str) or not v):
                raise ConfigError(f"learned.{name} must be a path to an .onnx file, got {v!r}")
        if not isinstance(self.threads, int) or self.threads < 1:
            raise ConfigError(f"learned.threads must be a positive integer, got {self.threads!r}")


class ErfnetMasks:
    """ERFNet in ONNX Runtime, batched: RGB images [B, H, W, 3] uint8 -> masks [B, H, W].

    :param path: the ``.onnx`` file (or its bytes) of ``drlth perception export``.
    :raises CheckpointError: missing or unloadable file. :raises ConfigError: not an ERFNet.
    """

    def __init__(self, path, threads: int = 1, providers=("CPUExecutionProvider",)) -> None:
        self.session = open_session(path, threads, list(providers), quiet=True)
        inp = self.session.get_inputs()[0]
        if inp.name != "image" or len(inp.shape) != 4 or inp.shape[1] != 3:
            raise ConfigError(f"not an exported ERFNet: input {inp.name!r} of shape {inp.shape}")
        self.height, self.width = int(inp.shape[2]), int(inp.shape[3])

    def logits(self, images: np.ndarray) -> np.ndarray:
        """:param images: [B, height, width, 3] uint8 RGB. :returns: float32 [B, C, h, w]."""
        a = np.asarray(images)
        if a.ndim != 4 or a.shape[1:] != (self.height, self.width, 3) or a.dtype != np.uint8:
            raise SensorDataError(
                f"camera images must be uint8 [B, {self.height}, {self.width}, 3], got "
                f"{a.dtype} {a.shape}"
            )
        x = np.ascontiguousarray(a.transpose(0, 3, 1, 2), np.float32) / np.float32(255)
        out = self.session.run(None, {"image": x})[0]
        if not np.isfinite(out).all():
            raise SensorDataError("ERFNet gave non-finite logits")
        return out

    def __call__(self, images: np.ndarray) -> np.ndarray:
        """:returns: uint8 [B, height, width], 1 = traversable (arg-max class 1)."""
        return (self.logits(images).argmax(axis=1) == 1).astype(np.uint8)


class BevnetMasks:
    """The BEV network in ONNX Runtime, batched: B point clouds -> BEV maps [B, S, S].

    :param path: the ``.onnx`` file (or its bytes) of ``drlth perception export``.
    :raises CheckpointError: missing or unloadable file. :raises ConfigError: not a BEV net.
    """

    def __init__(self, path, threads: int = 1, providers=("CPUExecutionProvider",)) -> None:
        self.session = open_session(path, threads, list(providers), quiet=True)
        names = [i.name for i in self.session.get_inputs()]
        if names != ["points", "mask"]:
            raise ConfigError(f"not an exported BEV network: inputs {names}")
        self.features = int(self.session.get_inputs()[0].shape[2])

    def logits(self, clouds: list[np.ndarray]) -> np.ndarray:
        """:param clouds: B arrays [N_b, >= 3] (x, y, z [m], then intensity; a column the
        network does not take is dropped, one it takes and the cloud lacks is 0).
        :returns: float32 [B, S, S]."""
        if not clouds:
            raise SensorDataError("no point clouds given")
        n = max(max(len(c) for c in clouds), 1)
        feats = np.zeros((len(clouds), n, self.features), np.float32)
        mask = np.zeros((len(clouds), n), bool)
        for b, c in enumerate(clouds):
            c = np.asarray(c, np.float32)
            if c.ndim != 2 or c.shape[1] < 3:
                raise SensorDataError(f"points must be [N, >= 3], got shape {c.shape}")
            if not np.isfinite(c).all():
                raise SensorDataError("points hold NaN or inf")
            k = min(c.shape[1], self.features)
            feats[b, : len(c), :k] = c[:, :k]
            mask[b, : len(c)] = True
        out = self.session.run(None, {"points": feats, "mask": mask})[0][:, 0]
        if not np.isfinite(out).all():
            raise SensorDataError("the BEV network gave non-finite logits")
        return out

    def __call__(self, clouds: list[np.ndarray]) -> np.ndarray:
        """:returns: uint8 [B, S, S], 1 where the logit is positive."""
        return (self.logits(clouds) > 0).astype(np.uint8)


def open_networks(
    config: LearnedPerceptionConfig, fpv_shape
) -> tuple[ErfnetMasks | None, BevnetMasks | None]:
    """The networks of ``config``, ERFNet checked against the FPV mask's shape (the BEV
    network's output size is dynamic in its graph: :meth:`LearnedPerception.sense` checks it).

    :raises ConfigError: no network, a missing file, a file of the wrong kind, or an ERFNet
        whose input is not ``fpv_shape``. :raises CheckpointError: a file ONNX Runtime cannot
        load.
    """
    if config.erfnet is None and config.bevnet is None:
        raise ConfigError(
            "perception: learned needs learned.erfnet and/or learned.bevnet (ONNX files of "
            "drlth perception export)"
        )
    for name in ("erfnet", "bevnet"):
        p = getattr(config, name)
        if p is not None and not Path(p).is_file():
            raise ConfigError(f"learned.{name}: ONNX file not found: {p}")
    erfnet = None if config.erfnet is None else ErfnetMasks(config.erfnet, config.threads)
    bevnet = None if config.bevnet is None else BevnetMasks(config.bevnet, config.threads)
    if erfnet is not None and (erfnet.height, erfnet.width) != tuple(fpv_shape):
        raise ConfigError(
            f"learned.erfnet takes {erfnet.height}x{erfnet.width} images; the FPV mask is "
            f"{fpv_shape[0]}x{fpv_shape[1]}"
        )
    return erfnet, bevnet


class LearnedPerception:
    """The raw sensors and the networks of ``perception: learned`` for one
    :class:`~drlth.envs.core.EnvCore` (module docstring).

    :param world: the core's :class:`~drlth.sim.world.World` (read only).
    :param config: the networks.
    :param fpv_shape, bev_shape: the observation's mask shapes (the networks must give them).
    """

    def __init__(self, world, config: LearnedPerceptionConfig, fpv_shape, bev_shape) -> None:
        from drlth.sim.sensors.raw import RawCameraConfig, RawSensorConfig, RawSensorRig

        self.erfnet, self.bevnet = open_networks(config, fpv_shape)
        cam = RawCameraConfig(width=int(fpv_shape[1]), height=int(fpv_shape[0]))
        self.rig = RawSensorRig.from_world(world, RawSensorConfig(camera=cam))
        self.mount = np.float32(self.rig.config.lidar.mount_height)
        s = float(world.sensor_config.bev_size) * float(world.sensor_config.bev_cell) / 2.0
        self.half_extent = np.float32(s)  # [m] the BEV grid's half side: points beyond it drop
        self.frames = self.rig.allocate(world.num_envs)  # the whole batch's buffers, reused
        self.bev_shape = tuple(bev_shape)

    def sense(self, world, envs: np.ndarray | None, fpv: np.ndarray, bev: np.ndarray) -> None:
        """Render the raw sensors of ``envs`` (None: every env, into reused buffers) and write
        the networks' masks into ``fpv[envs]`` and ``bev[envs]`` (the other modality's rows
        are left as they are)."""
        which = dict(camera=self.erfnet is not None, lidar=self.bevnet is not None)
        if envs is None:
            envs = slice(None)
            f = self.rig.render_world(world, self.frames, **which)
        else:
            envs = np.asarray(envs, np.int64)
            if not len(envs):
                return
            f = self.rig.render(
                world.robot_pose[envs], world.discs[envs], world.boxes[envs],
                world.weather[envs], world.seed[envs], world.steps[envs], **which,
            )  # fmt: skip
        if self.erfnet is not None:
            fpv[envs] = self.erfnet(f.rgb)
        if self.bevnet is not None:
            clouds = []
            h = self.half_extent
            for j in range(len(f.points)):
                keep = f.point_labels[j].reshape(-1) != 0
                p = f.points[j].reshape(-1, 4)[keep]
                # only the grid's points: the network ignores the others anyway
                p = p[(np.abs(p[:, 0]) < h) & (np.abs(p[:, 1]) < h)]
                p[:, 2] -= self.mount  # the sensor frame, as drlth data export writes it
                clouds.append(p)
            out = self.bevnet(clouds)
            if out.shape[1:] != self.bev_shape:
                raise ConfigError(
                    f"learned.bevnet gives {out.shape[1]}x{out.shape[2]} maps; the BEV map is "
                    f"{self.bev_shape[0]}x{self.bev_shape[1]}"
                )
            bev[envs] = out
