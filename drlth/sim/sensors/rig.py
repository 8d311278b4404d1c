"""SensorRig: LiDAR ranges, BEV map and FPV mask of many environments in one call.

Per environment, in one Numba function (:func:`observe_batch`, over a range of envs: the
step calls it on each chunk of envs, :meth:`SensorRig.observe` on a few envs):

1. LiDAR scan (exact agent and occluder hits) -> ranges [R];
2. LiDAR weather (dropout, spurious returns) -> reported ranges + BEV visibility;
3. BEV map from the visibility, the map and the agents; BEV label flips;
4. FPV mask from the camera tables, the map, occluders and agents; camera
   misses and flips.

Every random draw hashes (env seed, step, stream, index): the output of an
environment depends only on its own inputs, not on its slot in the batch.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.errors import MapError, SensorDataError
from drlth.sim.sensors.bev import BevTables, bev_flip, bev_render, bev_tables
from drlth.sim.sensors.camera import CameraTables, camera_tables, fpv_render, fpv_weather
from drlth.sim.sensors.config import (
    P_BEV_FLIP,
    P_CAM_FLIP,
    SensorConfig,
    Weather,
    camera_miss_probability,
    weather_table,
)
from drlth.sim.sensors.lidar import LidarBeams, lidar_beams, lidar_scan, lidar_weather
from drlth.sim.sensors.raster import SensorMap, chebyshev_clearance, pack_map


class SensorArgs(NamedTuple):
    """The arguments of :func:`observe_batch` after the scene, by name
    (:meth:`SensorRig.kernel_args`): the step's frame, the rig's tables (built once, read
    only; the sensors' own groups, as their kernels take them), the output buffers and
    scratch."""

    weather: np.ndarray  #: int64 [E] weather codes (:class:`Weather`)
    seed: np.ndarray  #: uint64 [E] seeds of the perception errors
    step: np.ndarray  #: int64 [E] step counters (a new draw each step)
    # the weather models
    wtab: np.ndarray  #: float64 [4, N_WEATHER_PARAMS] from ``weather_table``
    p_miss: np.ndarray  #: float64 [4, H*W] camera miss probability per weather and pixel
    miss_any: np.ndarray  #: bool [4] whether any of a weather's ``p_miss`` is > 0
    beams: LidarBeams  #: the LiDAR's beams
    bev_tables: BevTables  #: the BEV map's cells
    cam_tables: CameraTables  #: the camera's pixels and mount
    grid: SensorMap  #: the map
    # outputs and scratch, E rows each
    fpv: np.ndarray  #: uint8 [E, H, W] output
    bev: np.ndarray  #: uint8 [E, S, S] output
    ranges: np.ndarray  #: float32 [E, R] output [m]
    vis: np.ndarray  #: float32 [E, R] scratch: per-beam visible range
    occ: np.ndarray  #: float64 [E, K] scratch: distance to the first occluder per ray
    #: int32 [E, 2, N] scratch (N >= the inner BEV cells and the valid FPV pixels)
    cells: np.ndarray


@njit(cache=True, nogil=True)
def observe_batch(pose, discs, boxes, s, lo, hi):
    """The sensors of environments ``lo`` to ``hi - 1`` (see the module docstring), one
    after the other on the calling thread (it releases the GIL). The step runs it on each
    chunk of envs after that chunk's physics (:func:`drlth.sim.physics.run_chunks`), and
    :meth:`SensorRig.observe` on a few envs for the first frame of an episode: one kernel
    for both, so the sensors compile once.

    :param pose: float64 [E, 3]; discs float32 [E, Md, 4]; boxes float32 [E, Mb, 6].
    :param s: :class:`SensorArgs` for these E envs: the fpv, bev and ranges buffers are
        written (rows ``lo`` to ``hi - 1``).
    """
    for e in range(lo, hi):
        w = s.weather[e]
        sd = s.seed[e]
        st = s.step[e]
        wpar = s.wtab[w]
        p = pose[e]
        d = discs[e]
        b = boxes[e]
        ranges = s.ranges[e]
        vis = s.vis[e]
        cells = s.cells[e]
        bev = s.bev[e]
        fpv = s.fpv[e]
        lidar_scan(p, d, b, s.beams, s.grid, ranges)
        lidar_weather(ranges, vis, s.beams.max_range, wpar, sd, st)
        bev_render(p, d, b, vis, s.bev_tables, s.grid, cells, bev)
        bev_flip(bev, wpar[P_BEV_FLIP], sd, st)
        fpv_render(p, d, b, s.cam_tables, s.grid, s.occ[e], cells, fpv)
        fpv_weather(fpv, s.cam_tables.pix, s.p_miss[w], s.miss_any[w], wpar[P_CAM_FLIP], sd, st)


class SensorRig:
    """The UGV's LiDAR (ranges + BEV) and camera (FPV) over a shared map.

    :param config: sensor geometry and weather models.
    :param drivable: bool/uint8 [Y, X], nonzero = drivable ground.
    :param occluder: uint8 [Y, X], nonzero = blocks LiDAR and camera (buildings).
    :param origin: (2,) world x, y of the corner of cell (0, 0) [m].
    :param resolution: [m] cell side.
    """

    def __init__(
        self,
        config: SensorConfig,
        drivable: np.ndarray,
        occluder: np.ndarray,
        origin: np.ndarray | tuple[float, float],
        resolution: float,
    ) -> None:
        self.config = config
        self.code = pack_map(drivable, occluder)  # uint8 [Y, X]
        self.clearance = chebyshev_clearance(self.code)  # uint8 [Y, X]
        origin = np.asarray(origin, np.float64)
        if origin.shape != (2,) or not np.isfinite(origin).all():
            raise MapError(f"origin must be 2 finite numbers, got {origin!r}")
        if not (float(resolution) > 0.0):
            raise MapError(f"resolution must be positive, got {resolution}")
        self.origin = origin
        self.resolution = float(resolution)
        self.grid = SensorMap(
            code=self.code,
            clear=self.clearance,
            ox=float(origin[0]),
            oy=float(origin[1]),
            res=self.resolution,
        )
        c = config
        self.beams = lidar_beams(c.beams, c.lidar_range)
        self.bev_tables = bev_tables(c.bev_size, c.bev_cell, c.beams, c.lidar_range)
        self.cam_tables = camera_tables(
            c.fpv_width,
            c.fpv_height,
            c.camera_hfov_deg,
            c.camera_pitch_deg,
            c.camera_x,
            c.camera_y,
            c.camera_height,
            c.camera_range,
            c.camera_occluder_rays,
        )
        t = self.cam_tables
        self.weather_table = weather_table(c.weather)  # float64 [4, P]
        self.camera_miss = np.ascontiguousarray(
            np.stack(
                [camera_miss_probability(self.weather_table, w, t.s) for w in range(len(Weather))]
            )
            * t.valid
        )  # float64 [4, H*W]
        # the tables of every call of kernel_args (the frame and buffers: per call)
        self._args = SensorArgs(
            weather=None, seed=None, step=None,
            wtab=self.weather_table, p_miss=self.camera_miss,
            miss_any=np.ascontiguousarray((self.camera_miss > 0.0).any(axis=1)),
            beams=self.beams, bev_tables=self.bev_tables, cam_tables=t, grid=self.grid,
            fpv=None, bev=None, ranges=None, vis=None, occ=None, cells=None,
        )  # fmt: skip
        self._vis = np.zeros((0, c.beams), np.float32)
        self._occ = np.zeros((0, c.camera_occluder_rays), np.float64)
        self._n_cells = max(len(self.bev_tables.inner), len(t.pix), 1)
        self._cells = np.zeros((0, 2, self._n_cells), np.int32)

    def allocate(self, num_envs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Output buffers: fpv uint8 [E, H, W], bev uint8 [E, S, S], ranges float32 [E, R]."""
        c = self.config
        return (
            np.zeros((num_envs, c.fpv_height, c.fpv_width), np.uint8),
            np.zeros((num_envs, c.bev_size, c.bev_size), np.uint8),
            np.zeros((num_envs, c.beams), np.float32),
        )

    def kernel_args(
        self,
        weather: np.ndarray,
        seed: np.ndarray,
        step: np.ndarray,
        out: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> SensorArgs:
        """The arguments of :func:`observe_batch` after the scene (no checks): the frame
        (weather int64 [E], seed uint64 [E], step int64 [E]), the rig's tables, and the
        buffers ``out`` (fpv, bev, ranges from :meth:`allocate`) with scratch for their E
        envs. Also used by the step (:func:`drlth.sim.physics.run_chunks`)."""
        c = self.config
        fpv, bev, ranges = out
        e = fpv.shape[0]
        if self._vis.shape[0] < e:
            self._vis = np.zeros((e, c.beams), np.float32)
            self._occ = np.zeros((e, c.camera_occluder_rays), np.float64)
            self._cells = np.zeros((e, 2, self._n_cells), np.int32)
        return self._args._replace(
            weather=weather, seed=seed, step=step, fpv=fpv, bev=bev, ranges=ranges,
            vis=self._vis[:e], occ=self._occ[:e], cells=self._cells[:e],
        )  # fmt: skip

    def _check(self, pose, discs, boxes, weather, seed, step):
        pose = np.ascontiguousarray(pose, np.float64)
        if pose.ndim != 2 or pose.shape[1] != 3:
            raise SensorDataError(f"pose must have shape (E, 3), got {pose.shape}")
        e = pose.shape[0]
        discs = np.ascontiguousarray(discs, np.float32)
        if discs.ndim != 3 or discs.shape[0] != e or discs.shape[2] != 4:
            raise SensorDataError(f"discs must have shape ({e}, Md, 4), got {discs.shape}")
        boxes = np.ascontiguousarray(boxes, np.float32)
        if boxes.ndim != 3 or boxes.shape[0] != e or boxes.shape[2] != 6:
            raise SensorDataError(f"boxes must have shape ({e}, Mb, 6), got {boxes.shape}")
        for name, a in (("pose", pose), ("discs", discs), ("boxes", boxes)):
            if not np.isfinite(a).all():
                raise SensorDataError(f"{name} holds NaN or infinite values")
        if (discs[:, :, 2] < 0).any() or (boxes[:, :, 3:5] < 0).any():
            raise SensorDataError("disc radii and box half-sizes must be >= 0")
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

    def observe(
        self,
        pose: np.ndarray,
        discs: np.ndarray,
        boxes: np.ndarray,
        weather: np.ndarray,
        seed: np.ndarray,
        step: np.ndarray,
        out: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Render all sensors of E environments (on the calling thread: a step renders them
        in its own kernel calls, see :meth:`World.step <drlth.sim.world.World.step>`).

        :param pose: [E, 3] robot x, y [m], yaw [rad], world frame.
        :param discs: [E, Md, 4] x, y, radius, height (radius 0 = empty slot).
        :param boxes: [E, Mb, 6] cx, cy, yaw, half-length, half-width, height.
        :param weather: [E] int codes (:class:`Weather`).
        :param seed: [E] uint64 per-environment seed of the perception errors.
        :param step: [E] int step counter (a new draw each step).
        :param out: optional buffers from :meth:`allocate`, written in place.
        :returns: fpv uint8 [E, H, W], bev uint8 [E, S, S] (both {0, 1}),
            ranges float32 [E, R] [m].
        :raises SensorDataError: on wrong shapes, NaN, bad weather codes.
        """
        pose, discs, boxes, weather, seed, step = self._check(
            pose, discs, boxes, weather, seed, step
        )
        e = pose.shape[0]
        if out is None:
            out = self.allocate(e)
        fpv, bev, ranges = out
        c = self.config
        for name, a, shape, dt in (
            ("fpv", fpv, (e, c.fpv_height, c.fpv_width), np.uint8),
            ("bev", bev, (e, c.bev_size, c.bev_size), np.uint8),
            ("ranges", ranges, (e, c.beams), np.float32),
        ):
            if a.shape != shape or a.dtype != dt or not a.flags.c_contiguous:
                raise SensorDataError(
                    f"out buffer {name} must be a C-contiguous {np.dtype(dt).name} array of "
                    f"shape {shape}, got {a.dtype} {a.shape}"
                )
        observe_batch(pose, discs, boxes, self.kernel_args(weather, seed, step, out), 0, e)
        return fpv, bev, ranges
