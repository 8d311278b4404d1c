"""``drlth data export``: episodes rendered by the raw sensors, written as Cityscapes- and
SemanticKITTI-format folders (docs/PERCEPTION.md, "Data export").

A native VectorEnv of ``env_id`` (``envs`` episodes side by side, env i seeded ``seed + i``,
later episodes drawn from each env's own generator) is driven by a deterministic policy (the
CLI's: the privileged teacher of :mod:`drlth.rl.teacher`; this layer takes it as a
callable). Every ``every`` control steps of an episode, from its first state, the raw
sensors (:class:`~drlth.sim.sensors.raw.RawSensorRig`) of the recorded envs are rendered and
written::

    OUT/camera/leftImg8bit/<split>/<Town>/<Town>_<episode:06d>_<step:06d>_leftImg8bit.png
    OUT/camera/gtFine/<split>/<Town>/<Town>_<episode:06d>_<step:06d>_gtFine_labelIds.png
    OUT/camera/drlth_meta.csv
    OUT/lidar/sequences/<episode:02d>/velodyne/<step:06d>.bin
    OUT/lidar/sequences/<episode:02d>/labels/<step:06d>.label
    OUT/lidar/sequences/<episode:02d>/bev/<step:06d>.png
    OUT/lidar/drlth_meta.csv

Labels (:data:`CAMERA_NAMES`, :data:`LIDAR_NAMES`, ids from
:data:`~drlth.perception.data.classes.SIM_CLASSES`):

* camera: a pixel of the rig's label image (the FPV mask, bit for bit) is ``road``; every
  other pixel takes the class of the semantic image, except drivable ground outside the
  mask (beyond the FPV's 40 m, or behind an occluder ray), which is ``far_road``
  (Cityscapes ``ground``: not traversable, no trainId). So the traversable table of the
  loader gives back exactly the rig's label image;
* LiDAR: drivable ground ``road`` (40), other ground ``sidewalk`` (48), walls ``building`` /
  ``vegetation``, agents by class, rain's spurious returns ``outlier`` (1, ignored); points
  in the sensor frame (z from the LiDAR, mounted ``RawLidarConfig.mount_height`` above the
  ground), beams without a return left out;
* BEV target: the simulator's geometric BEV map of the same state in sunny weather (its
  noise-free map; the LiDAR's rain does not change it), for ``target: maps``.

``yaw_jitter_deg`` renders each frame with the robot turned on the spot (the sensors, labels
and BEV map of that pose; the episode drives on unchanged): the teacher keeps the camera
on its lane, so without it the frames look alike (a fixed mask scores a high mIoU).

Same arguments, same files, byte for byte.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drlth.errors import ConfigError
from drlth.perception.data.cityscapes import CityscapesWriter
from drlth.perception.data.classes import SIM_CLASSES
from drlth.perception.data.frames import CameraFrame, LidarFrame, encode_classes
from drlth.perception.data.semantickitti import SemanticKittiWriter

#: SceneClass code -> SIM_CLASSES name of a camera pixel (the label image decides ``road``).
CAMERA_NAMES: tuple[str, ...] = (
    "sky", "far_road", "sidewalk", "building", "vegetation", "pedestrian", "cyclist",
    "vehicle", "parked_car", "barrier", "rain_noise",
)  # fmt: skip
#: SceneClass code -> SIM_CLASSES name of a LiDAR point (code 0, no return, is never written).
LIDAR_NAMES: tuple[str, ...] = ("sky", "road") + CAMERA_NAMES[2:]
#: Episodes a SemanticKITTI folder can number (sequences 00-99).
MAX_EPISODES = 100
WEATHERS = ("sunny", "night", "fog", "rain", "random")
#: What a driver is: built on the env, then called once per control step for [E, 2] actions.
Driver = Callable[[object], Callable[[], np.ndarray]]


@dataclass(frozen=True)
class ExportSummary:
    """What :func:`export_dataset` wrote."""

    frames: int
    episodes: int
    """episodes with at least one frame"""
    steps: int
    """control steps of the VectorEnv"""
    camera: Path
    lidar: Path


def check_export_out(out: str | Path) -> Path:
    """``out`` must be a new or empty folder in an existing one; raises :class:`ConfigError`."""
    p = Path(out)
    parent = p.parent if str(p.parent) else Path(".")
    if parent.exists() and not parent.is_dir():
        raise ConfigError(f"--out {p}: {parent} is a file, not a folder")
    if not parent.is_dir():
        raise ConfigError(f"--out {p}: its parent folder {parent} does not exist")
    if p.exists():
        if not p.is_dir():
            raise ConfigError(f"--out {p} is a file, not a folder")
        if any(p.iterdir()):
            raise ConfigError(f"--out {p} is not empty (export writes into a new or empty folder)")
    from drlth.paths import output_dir

    return output_dir(p, "--out")


def camera_label_ids(label: np.ndarray, semantic: np.ndarray) -> np.ndarray:
    """uint8 Cityscapes labelIds of a rendered image (module docstring).

    :param label: uint8 [H, W] the rig's label image (1 traversable).
    :param semantic: uint8 [H, W] its SceneClass image.
    """
    ids = encode_classes(semantic, CAMERA_NAMES)
    ids[label == 1] = SIM_CLASSES["road"].cityscapes_id
    return ids


def lidar_label_ids(point_labels: np.ndarray) -> np.ndarray:
    """uint32 SemanticKITTI ids of a cloud's SceneClass labels (returns only, no code 0)."""
    return encode_classes(point_labels, LIDAR_NAMES, "kitti")


def yaw_jitter(seed: int, episode: int, step: int, max_deg: float) -> float:
    """The turn [rad] of frame (``episode``, ``step``) of an export with ``seed``: uniform in
    +-``max_deg``, from its own generator (the same in any batch or frame order)."""
    rng = np.random.default_rng([seed, episode, step])
    return float(np.deg2rad(rng.uniform(-max_deg, max_deg)))


def export_dataset(
    env_id: str,
    out: str | Path,
    frames: int,
    driver: Driver,
    *,
    envs: int = 4,
    every: int = 5,
    seed: int = 0,
    weather: str = "random",
    episodes: int = MAX_EPISODES,
    split: str = "train",
    image_size: int = 84,
    yaw_jitter_deg: float = 0.0,
    progress: Callable[[int], None] | None = None,
) -> ExportSummary:
    """Render and write ``frames`` frames of ``env_id`` into ``out`` (module docstring).

    :param driver: ``driver(env)`` returns the per-step action function (deterministic).
    :param envs: episodes run side by side.
    :param every: write an episode's state every ``every`` control steps (from step 0).
    :param weather: the env's weather (``random``: drawn per episode by its generator).
    :param episodes: at most this many episodes are recorded (<= 100).
    :param yaw_jitter_deg: render each frame with the robot turned on the spot by a uniform
        draw in +-this [deg] (:func:`yaw_jitter`; the driving is not changed).
    :param progress: called with the number of frames written so far.
    :raises ConfigError: bad arguments or output folder (before anything is simulated).
    """
    if frames < 1 or envs < 1 or every < 1 or image_size < 8:
        raise ConfigError("--frames, --envs and --every must be >= 1 and --size >= 8")
    if not 0.0 <= yaw_jitter_deg <= 180.0:
        raise ConfigError(f"--yaw-jitter must be in 0..180 deg, got {yaw_jitter_deg}")
    if not 1 <= episodes <= MAX_EPISODES:
        raise ConfigError(f"--episodes must be in 1..{MAX_EPISODES} (SemanticKITTI numbers 00-99)")
    if weather not in WEATHERS:
        raise ConfigError(f"--weather must be one of {', '.join(WEATHERS)}, got {weather!r}")
    if not split or "/" in split:
        raise ConfigError(f"--split {split!r}: a folder name without '/'")
    from drlth.envs.registration import base_config

    base_config(env_id)  # an unknown id fails here, before the folder is made
    out = check_export_out(out)

    from drlth.envs import make_vec
    from drlth.sim.sensors import WEATHER_NAMES
    from drlth.sim.sensors.raw import RawCameraConfig, RawSensorConfig, RawSensorRig

    envs = min(envs, episodes)
    env = make_vec(env_id, envs, seed=seed, history=1, weather=weather)
    world = env.core.world
    town = world.town.name
    if not town or "_" in town or "/" in town:
        raise ConfigError(f"town name {town!r} cannot name a Cityscapes city")
    rig = RawSensorRig.from_world(
        world, RawSensorConfig(camera=RawCameraConfig(width=image_size, height=image_size))
    )
    mount = np.float32(rig.config.lidar.mount_height)
    act = driver(env)
    episode = np.arange(envs)  # episode number of each env's current episode
    next_episode = envs
    written, steps, used = 0, 0, set()
    cam_root, lid_root = out / "camera", out / "lidar"
    with CityscapesWriter(cam_root, split) as cam, SemanticKittiWriter(lid_root) as lid:
        while written < frames:
            rec = np.flatnonzero((episode < episodes) & (world.steps % every == 0))
            rec = rec[: frames - written]
            if len(rec):
                pose = world.robot_pose[rec].copy()
                if yaw_jitter_deg > 0:
                    pose[:, 2] += [
                        yaw_jitter(seed, int(episode[e]), int(world.steps[e]), yaw_jitter_deg)
                        for e in rec
                    ]
                state = (pose, world.discs[rec], world.boxes[rec])
                seeds, counters = world.seed[rec], world.steps[rec]
                f = rig.render(*state, world.weather[rec], seeds, counters)
                sunny = np.zeros(len(rec), np.int64)
                _, bev, _ = world.sensors.observe(*state, sunny, seeds, counters)
                for j, e in enumerate(rec):
                    tags = (town, WEATHER_NAMES[int(world.weather[e])])
                    ep, k = int(episode[e]), int(world.steps[e])
                    ids = camera_label_ids(f.label[j], f.semantic[j])
                    cam.write(CameraFrame(f.rgb[j], ids, *tags), town, ep, k)
                    lab = f.point_labels[j].reshape(-1)
                    keep = lab != 0
                    pts = f.points[j].reshape(-1, 4)[keep]
                    pts[:, 2] -= mount  # the sensor frame
                    lf = LidarFrame(pts, lidar_label_ids(lab[keep]), bev[j].copy(), *tags)
                    lid.write(lf, ep, k)
                    used.add(ep)
                written += len(rec)
                if progress is not None:
                    progress(written)
            if written >= frames or (episode >= episodes).all():
                break
            _, _, term, trunc, _ = env.step(act())
            steps += 1
            for e in np.flatnonzero(term | trunc):  # SAME_STEP autoreset: a new episode
                episode[e] = next_episode
                next_episode += 1
    env.close()
    return ExportSummary(written, len(used), steps, cam_root, lid_root)
