"""RawSensorRig: the RGB camera and the VLP-16-like LiDAR of many environments in one call.

Per environment, in one Numba kernel (``prange`` over environments): the episode's look
from its seed (:func:`~.appearance.appearance`), then the camera (:func:`~.camera.
camera_env`: image, label, semantic image) and the LiDAR (:func:`~.lidar.lidar_env`:
organised labelled cloud). An environment's output depends only on its own pose,
primitives, weather, seed and step, not on its slot in the batch.

The rig reads the world through its public state only (:meth:`RawSensorRig.from_world`,
:meth:`RawSensorRig.render_world`): the robot poses, the sensor primitives ``World.discs``
(pedestrians then cyclists) and ``World.boxes`` (vehicles, then parked cars, then
barriers, as ``drlth.sim.kernels.pack_primitives`` lays them out), the weather codes, the
episode seeds and the step counters.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from drlth.errors import ConfigError, SensorDataError
from drlth.maps.town import Surface
from drlth.sim.sensors.config import SensorConfig, Weather
from drlth.sim.sensors.raw.appearance import N_APPEARANCE, RawLook, appearance, weather_ranges
from drlth.sim.sensors.raw.camera import (
    CameraScratch,
    RawCameraTables,
    camera_env,
    camera_scratch,
    raw_camera_tables,
)
from drlth.sim.sensors.raw.config import RawSensorConfig, SceneClass
from drlth.sim.sensors.raw.lidar import LidarScratch, lidar_env, lidar_scratch, raw_lidar_tables
from drlth.sim.sensors.raw.scene import RawAgents, SceneArrays, road_paint, scene_arrays
from drlth.sim.sensors.raw.weather import GAMMA_LUT

_AGENT_CLASSES = frozenset(
    int(c)
    for c in (
        SceneClass.PEDESTRIAN,
        SceneClass.CYCLIST,
        SceneClass.VEHICLE,
        SceneClass.PARKED_CAR,
        SceneClass.BARRIER,
    )
)


class RawFrames(NamedTuple):
    """What the raw sensors of E environments give at one step."""

    rgb: np.ndarray
    """uint8 [E, H, W, 3] camera image"""
    label: np.ndarray
    """uint8 [E, H, W] 1 = traversable (the FPV mask's definition, no noise)"""
    semantic: np.ndarray
    """uint8 [E, H, W] :class:`SceneClass` of each pixel (sky: NONE)"""
    points: np.ndarray
    """float32 [E, R, C, 4] x, y, z [m] (robot frame, z up from the ground), intensity
    (0..1); all zeros where a beam has no return"""
    point_labels: np.ndarray
    """uint8 [E, R, C] :class:`SceneClass` of each point (NONE: no return)"""


class RawRequest(NamedTuple):
    """One render of E environments: their state and which sensors to draw
    (:meth:`RawSensorRig.render`'s arguments, checked)."""

    pose: np.ndarray
    """float64 [E, 3] robot x, y [m], yaw [rad], world frame"""
    discs: np.ndarray
    """float32 [E, Md, 4] x, y, radius, height (radius 0: empty slot)"""
    boxes: np.ndarray
    """float32 [E, Mb, 6] cx, cy, yaw, half-length, half-width, height"""
    weather: np.ndarray
    """int64 [E] weather codes (:class:`~drlth.sim.sensors.Weather`)"""
    seed: np.ndarray
    """uint64 [E] episode seeds (the look of the episode and every draw)"""
    step: np.ndarray
    """int64 [E] step counters (a new frame of noise each step)"""
    camera: bool
    """render the camera (else its buffers are left as they are)"""
    lidar: bool
    """render the LiDAR (else its buffers are left as they are)"""


class RawModels(NamedTuple):
    """The rig's constants besides its tables: the classes of the primitive slots and the
    weather models (the fields of every env's :class:`~.scene.RawAgents` and
    :class:`~.appearance.RawLook` that are not its own)."""

    dcls: np.ndarray
    """uint8 [Md] :class:`SceneClass` of each disc slot"""
    bcls: np.ndarray
    """uint8 [Mb] :class:`SceneClass` of each box slot"""
    wr: np.ndarray
    """float64 [N_WEATHER_RANGES] the weather ranges (:func:`~.appearance.weather_ranges`)"""
    rain: np.ndarray
    """float64 [4] the LiDAR's rain model: dropout, spurious, spurious_min, spurious_max"""
    lut: np.ndarray
    """uint8 [LUT_SIZE] the camera's gamma table (:data:`~.weather.GAMMA_LUT`)"""


@njit(cache=True)
def render_env(e, req, models, ct, lt, sc, app, cs, ls, out):
    """Environment ``e``'s part of :func:`render_batch` (arguments as there): its look,
    then its camera and its LiDAR on its rows of the groups."""
    seed = req.seed[e]
    step = req.step[e]
    wr = models.wr
    appearance(seed, req.weather[e], wr, app[e])
    agents = RawAgents(req.discs[e], req.boxes[e], models.dcls, models.bcls)
    look = RawLook(seed, step, app[e], wr, models.lut, models.rain)
    frames = RawFrames(
        out.rgb[e], out.label[e], out.semantic[e], out.points[e], out.point_labels[e]
    )
    if req.camera:
        camera_env(
            req.pose[e], agents, look, ct, sc,
            CameraScratch(cs.wall_m[e], cs.reach_m[e], cs.wall[e], cs.t[e], cs.kind[e], cs.hid[e]),
            frames,
        )  # fmt: skip
    if req.lidar:
        lidar_env(
            req.pose[e], agents, look, lt, sc,
            LidarScratch(ls.wall_m[e], ls.wall[e], ls.d[e], ls.kind[e], ls.hid[e]), frames,
        )  # fmt: skip


@njit(cache=True, parallel=True)
def render_batch(req, models, ct, lt, sc, app, cs, ls, out):
    """The raw sensors of E environments, on the Numba threads.

    Every group is flat (arrays and scalars): the ``prange`` loop passes a named tuple to
    its body field by field and fails on a named tuple of named tuples.

    :param req: :class:`RawRequest` (the envs' state, which sensors).
    :param models: :class:`RawModels` (slot classes, weather ranges, rain model, gamma
        table).
    :param ct, lt: the camera's and the LiDAR's tables; sc: the scene.
    :param app: float64 [E, N_APPEARANCE] scratch (each env's look).
    :param cs, ls: the camera's and the LiDAR's scratch (:class:`~.camera.CameraScratch`,
        :class:`~.lidar.LidarScratch`).
    :param out: :class:`RawFrames` [E, ...], written.
    """
    for e in prange(req.pose.shape[0]):
        render_env(e, req, models, ct, lt, sc, app, cs, ls, out)


@njit(cache=True)
def render_serial(req, models, ct, lt, sc, app, cs, ls, out):
    """:func:`render_batch` on the calling thread only."""
    for e in range(req.pose.shape[0]):
        render_env(e, req, models, ct, lt, sc, app, cs, ls, out)


def slot_classes(pedestrians: int, cyclists: int, vehicles: int, parked_cars: int,
                 barriers: int) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Classes of the simulator's primitive slots: discs (pedestrians, cyclists) and boxes
    (vehicles, parked cars, barriers), in ``World.discs`` / ``World.boxes`` order."""
    discs = np.array(
        [SceneClass.PEDESTRIAN] * pedestrians + [SceneClass.CYCLIST] * cyclists, np.uint8
    )
    boxes = np.array(
        [SceneClass.VEHICLE] * vehicles
        + [SceneClass.PARKED_CAR] * parked_cars
        + [SceneClass.BARRIER] * barriers,
        np.uint8,
    )
    return discs, boxes


class RawSensorRig:
    """The UGV's raw camera (RGB, label, semantic image) and LiDAR (labelled cloud).

    :param config: the raw sensors (image size, LiDAR, weather ranges, building heights).
    :param sensor: the FPV's configuration, whose camera model (pose, field of view,
        occluder rays) the camera reuses, and whose rain model the LiDAR reuses.
    :param scene: the town's static rasters (:func:`~.scene.scene_arrays`).
    :param disc_classes, box_classes: uint8 [Md], [Mb] :class:`SceneClass` of each primitive
        slot (agent classes only).
    :raises ConfigError: when a wall could be lower than the camera or the LiDAR.
    """

    def __init__(
        self,
        config: RawSensorConfig,
        sensor: SensorConfig,
        scene: SceneArrays,
        disc_classes: np.ndarray,
        box_classes: np.ndarray,
    ) -> None:
        lowest = min(config.building_height[0], config.vegetation_height[0])
        mount = max(sensor.camera_height, config.lidar.mount_height)
        if lowest < mount:
            raise ConfigError(
                f"raw walls must be at least as tall as the camera and the LiDAR ({mount} m), so "
                f"that void cells hide the ground behind them as the FPV's occluders do; the "
                f"lowest is {lowest} m"
            )
        self.config = config
        self.sensor = sensor
        self.scene = scene
        self.disc_classes = self._classes("disc_classes", disc_classes)
        self.box_classes = self._classes("box_classes", box_classes)
        self.camera_tables: RawCameraTables = raw_camera_tables(
            sensor, config.camera, config.weather.headlight_half_angle_deg
        )
        self.lidar_tables = raw_lidar_tables(config.lidar)
        self.weather_ranges = weather_ranges(config)
        r = sensor.weather.rain
        self.rain = np.array(
            [r.lidar_dropout, r.spurious, r.spurious_min, r.spurious_max], np.float64
        )
        self._cs: CameraScratch = camera_scratch(0, self.camera_tables)
        self._ls: LidarScratch = lidar_scratch(0, self.lidar_tables)
        self._app = np.zeros((0, N_APPEARANCE))

    @staticmethod
    def _classes(name: str, a) -> np.ndarray:
        a = np.ascontiguousarray(a, np.uint8)
        if a.ndim != 1:
            raise ConfigError(f"{name} must be 1-D, got shape {a.shape}")
        if len(a) > 32767:  # the kernels keep slot indices as int16
            raise ConfigError(f"{name}: at most 32767 slots, got {len(a)}")
        bad = sorted(set(a.tolist()) - _AGENT_CLASSES)
        if bad:
            raise ConfigError(f"{name} holds codes that are not agent classes: {bad}")
        return a

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_town(
        cls,
        town,
        config: RawSensorConfig | None = None,
        sensor: SensorConfig | None = None,
        *,
        walk: np.ndarray | None = None,
        disc_classes=(),
        box_classes=(),
        code: np.ndarray | None = None,
        clear: np.ndarray | None = None,
    ) -> RawSensorRig:
        """A rig on a :class:`~drlth.maps.TownMap` (lane paint from its lanes; zebra stripes
        on the crosswalk band of ``walk``, :func:`drlth.sim.walkers.walk_levels`)."""
        config = config or RawSensorConfig()
        w = config.weather
        scene = scene_arrays(
            np.asarray(town.surface, np.uint8),
            town.origin,
            town.resolution,
            block_m=config.block_m,
            street_light_spacing=w.street_light_spacing,
            street_light_radius=w.street_light_radius,
            paint=road_paint(town, walk),
            code=code,
            clear=clear,
        )
        return cls(config, sensor or SensorConfig(), scene, disc_classes, box_classes)

    @classmethod
    def from_world(cls, world, config: RawSensorConfig | None = None) -> RawSensorRig:
        """A rig on a :class:`~drlth.sim.world.World`'s town, camera and primitive slots
        (read-only: its town, walk levels, sensor config and rasters, scenario counts)."""
        sc = world.scenario
        dcls, bcls = slot_classes(
            sc.pedestrians, sc.cyclists, sc.vehicles, sc.parked_cars, sc.barriers
        )
        return cls.from_town(
            world.town,
            config,
            world.sensor_config,
            walk=world.walkable,
            disc_classes=dcls,
            box_classes=bcls,
            code=world.sensors.code,
            clear=world.sensors.clearance,
        )

    @classmethod
    def from_rasters(
        cls,
        drivable: np.ndarray,
        occluder: np.ndarray,
        origin,
        resolution: float,
        config: RawSensorConfig | None = None,
        sensor: SensorConfig | None = None,
        *,
        disc_classes=(),
        box_classes=(),
    ) -> RawSensorRig:
        """A rig on bare rasters (as :class:`~drlth.sim.sensors.SensorRig` takes them): the
        drivable cells are road, the occluders void, the rest sidewalk; no paint."""
        drivable = np.asarray(drivable) != 0
        occluder = np.asarray(occluder) != 0
        if drivable.shape != occluder.shape:
            raise ConfigError(
                f"drivable and occluder must have one shape, got {drivable.shape}, {occluder.shape}"
            )
        surface = np.full(drivable.shape, Surface.SIDEWALK, np.uint8)
        surface[drivable] = Surface.DRIVING
        surface[occluder] = Surface.VOID
        config = config or RawSensorConfig()
        w = config.weather
        from drlth.sim.sensors.raster import pack_map

        scene = scene_arrays(
            surface,
            origin,
            resolution,
            block_m=config.block_m,
            street_light_spacing=w.street_light_spacing,
            street_light_radius=w.street_light_radius,
            code=pack_map(drivable, occluder),  # the FPV's codes: drivable may overlap void
        )
        return cls(config, sensor or SensorConfig(), scene, disc_classes, box_classes)

    # ------------------------------------------------------------------ rendering

    def allocate(self, num_envs: int) -> RawFrames:
        """Output buffers for ``num_envs`` environments."""
        c = self.config
        e = num_envs
        return RawFrames(
            rgb=np.zeros((e, c.camera.height, c.camera.width, 3), np.uint8),
            label=np.zeros((e, c.camera.height, c.camera.width), np.uint8),
            semantic=np.zeros((e, c.camera.height, c.camera.width), np.uint8),
            points=np.zeros((e, c.lidar.rings, c.lidar.columns, 4), np.float32),
            point_labels=np.zeros((e, c.lidar.rings, c.lidar.columns), np.uint8),
        )

    def _scratch(self, num_envs: int) -> tuple[CameraScratch, LidarScratch, np.ndarray]:
        if self._app.shape[0] < num_envs:
            self._cs = camera_scratch(num_envs, self.camera_tables)
            self._ls = lidar_scratch(num_envs, self.lidar_tables)
            self._app = np.zeros((num_envs, N_APPEARANCE))
        return self._cs, self._ls, self._app

    def _check(self, pose, discs, boxes, weather, seed, step):
        pose = np.ascontiguousarray(pose, np.float64)
        if pose.ndim != 2 or pose.shape[1] != 3:
            raise SensorDataError(f"pose must have shape (E, 3), got {pose.shape}")
        e = pose.shape[0]
        md, mb = len(self.disc_classes), len(self.box_classes)
        discs = np.ascontiguousarray(discs, np.float32)
        if discs.shape != (e, md, 4):
            raise SensorDataError(
                f"discs must have shape ({e}, {md}, 4) (one class per slot), got {discs.shape}"
            )
        boxes = np.ascontiguousarray(boxes, np.float32)
        if boxes.shape != (e, mb, 6):
            raise SensorDataError(
                f"boxes must have shape ({e}, {mb}, 6) (one class per slot), got {boxes.shape}"
            )
        for name, a in (("pose", pose), ("discs", discs), ("boxes", boxes)):
            bad = ~np.isfinite(a)
            if bad.any():
                where = np.argwhere(bad)[0].tolist()
                raise SensorDataError(
                    f"{name} holds NaN or infinite values (first at index {where}); the raw "
                    "sensors render only finite states"
                )
        if (discs[:, :, 2:4] < 0).any() or (boxes[:, :, 3:6] < 0).any():
            raise SensorDataError("disc radii, box half-sizes and heights must be >= 0")
        weather = np.ascontiguousarray(weather, np.int64)
        seed = np.ascontiguousarray(seed, np.uint64)
        step = np.ascontiguousarray(step, np.int64)
        for name, a in (("weather", weather), ("seed", seed), ("step", step)):
            if a.shape != (e,):
                raise SensorDataError(f"{name} must have shape ({e},), got {a.shape}")
        if ((weather < 0) | (weather >= len(Weather))).any():
            raise SensorDataError(
                f"weather codes must be in 0..{len(Weather) - 1} (sunny, night, fog, rain), "
                f"got {np.unique(weather).tolist()}"
            )
        if (step < 0).any():
            raise SensorDataError("step counters must be >= 0")
        return pose, discs, boxes, weather, seed, step

    def _check_out(self, out: RawFrames, e: int) -> None:
        want = self.allocate(0)
        for name, a, ref in zip(RawFrames._fields, out, want):
            shape = (e,) + ref.shape[1:]
            if (
                not isinstance(a, np.ndarray)
                or a.shape != shape
                or a.dtype != ref.dtype
                or not a.flags.c_contiguous
            ):
                raise SensorDataError(
                    f"out buffer {name} must be a C-contiguous {ref.dtype} array of shape "
                    f"{shape}, got {getattr(a, 'dtype', type(a))} {getattr(a, 'shape', '')}"
                )

    def render(
        self,
        pose: np.ndarray,
        discs: np.ndarray,
        boxes: np.ndarray,
        weather: np.ndarray,
        seed: np.ndarray,
        step: np.ndarray,
        out: RawFrames | None = None,
        *,
        parallel: bool = True,
        camera: bool = True,
        lidar: bool = True,
    ) -> RawFrames:
        """Render the raw sensors of E environments.

        :param pose: [E, 3] robot x, y [m], yaw [rad], world frame.
        :param discs: [E, Md, 4] x, y, radius, height (radius 0 = empty slot).
        :param boxes: [E, Mb, 6] cx, cy, yaw, half-length, half-width, height.
        :param weather: [E] int codes (:class:`~drlth.sim.sensors.Weather`).
        :param seed: [E] uint64 episode seeds (the look of the episode and every draw).
        :param step: [E] int step counters (a new frame of noise each step).
        :param out: optional buffers from :meth:`allocate`, written in place.
        :param parallel: run the envs on the Numba threads (else on the calling thread).
        :param camera, lidar: render these sensors (the other's buffers are left as they are).
        :raises SensorDataError: on wrong shapes, NaN or infinite values, bad weather codes.
        """
        pose, discs, boxes, weather, seed, step = self._check(
            pose, discs, boxes, weather, seed, step
        )
        e = pose.shape[0]
        if out is None:
            out = self.allocate(e)
        self._check_out(out, e)
        cs, ls, app = self._scratch(e)
        req = RawRequest(pose, discs, boxes, weather, seed, step, bool(camera), bool(lidar))
        models = RawModels(
            self.disc_classes, self.box_classes, self.weather_ranges, self.rain, GAMMA_LUT
        )
        kernel = render_batch if parallel else render_serial
        kernel(
            req, models, self.camera_tables, self.lidar_tables, self.scene, app[:e],
            _rows(cs, e), _rows(ls, e), RawFrames(*out),
        )  # fmt: skip
        return out

    def render_world(self, world, out: RawFrames | None = None, **kwargs) -> RawFrames:
        """:meth:`render` of a :class:`~drlth.sim.world.World`'s current state (read-only)."""
        return self.render(
            world.robot_pose, world.discs, world.boxes, world.weather, world.seed, world.steps,
            out, **kwargs,
        )  # fmt: skip


def _rows(scratch, e: int):
    """The first ``e`` environments' rows of a scratch named tuple."""
    return type(scratch)(*(a[:e] for a in scratch))


def cloud(frames: RawFrames, e: int) -> tuple[np.ndarray, np.ndarray]:
    """Environment ``e``'s returns as a list: points float32 [N, 4] (x, y, z, intensity) and
    labels uint8 [N] (the layout of KITTI's ``.bin`` and SemanticKITTI's ``.label``)."""
    lab = frames.point_labels[e].reshape(-1)
    keep = lab != SceneClass.NONE
    return frames.points[e].reshape(-1, 4)[keep], lab[keep]
