"""Struct-of-arrays state of the vehicles and cyclists of E envs, and its step.

Names follow docs/ARCHITECTURE.md (``veh_pos``, ``veh_yaw``, ``veh_speed``,
``veh_length``, ``veh_width``, ``cyc_pos``, ``cyc_yaw``, ``cyc_speed``) plus the
lane-following state: ``*_lane`` (lane index), ``*_s`` (arc length on it [m]),
``*_nchg`` (lane changes so far, the counter of the turn hash) and the cyclist's
lateral offset ``cyc_d`` from the lane centre [m] (left positive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from drlth.errors import SensorDataError
from drlth.sim.state import Cyclists, Vehicles
from drlth.sim.traffic.kernels import Obstacles, traffic_step
from drlth.sim.traffic.lanes import LaneGraph
from drlth.sim.traffic.params import CyclistParams, VehicleParams

VEHICLE_HEIGHT = 1.5
"""[m] sensor height of a vehicle box"""
CYCLIST_HEIGHT = 1.7
"""[m] sensor height of a cyclist disc"""


@dataclass(frozen=True)
class TrafficState:
    """Vehicles [E, Mv] and cyclists [E, Mc] (arrays are mutated in place by ``step``).

    ``env_seed`` [E] uint64 seeds the turn choices of env e (a trajectory does
    not depend on the env's position in the batch).
    """

    env_seed: np.ndarray  # [E] uint64
    veh_lane: np.ndarray  # [E, Mv] int32
    veh_s: np.ndarray  # [E, Mv] float32 [m]
    veh_nchg: np.ndarray  # [E, Mv] int32
    veh_pos: np.ndarray  # [E, Mv, 2] float32, box centre [m]
    veh_yaw: np.ndarray  # [E, Mv] float32 [rad]
    veh_speed: np.ndarray  # [E, Mv] float32 [m/s]
    veh_length: np.ndarray  # [E, Mv] float32 [m]
    veh_width: np.ndarray  # [E, Mv] float32 [m]
    veh_vdes: np.ndarray  # [E, Mv] float32 desired speed [m/s]
    veh_active: np.ndarray  # [E, Mv] bool
    cyc_lane: np.ndarray  # [E, Mc] int32
    cyc_s: np.ndarray  # [E, Mc] float32 [m]
    cyc_nchg: np.ndarray  # [E, Mc] int32
    cyc_d: np.ndarray  # [E, Mc] float32 lateral offset, left positive [m]
    cyc_pos: np.ndarray  # [E, Mc, 2] float32 [m]
    cyc_yaw: np.ndarray  # [E, Mc] float32 [rad]
    cyc_speed: np.ndarray  # [E, Mc] float32 [m/s]
    cyc_vdes: np.ndarray  # [E, Mc] float32 [m/s]
    cyc_radius: np.ndarray  # [E, Mc] float32 [m]
    cyc_active: np.ndarray  # [E, Mc] bool

    @classmethod
    def empty(cls, n_env: int, n_veh: int, n_cyc: int) -> TrafficState:
        """All slots inactive; capacities ``n_veh`` vehicles and ``n_cyc`` cyclists per env."""
        f32 = np.float32
        kw: dict[str, np.ndarray] = {"env_seed": np.zeros(n_env, np.uint64)}
        for name, m in (("veh", n_veh), ("cyc", n_cyc)):
            kw[f"{name}_lane"] = np.zeros((n_env, m), np.int32)
            kw[f"{name}_nchg"] = np.zeros((n_env, m), np.int32)
            kw[f"{name}_pos"] = np.zeros((n_env, m, 2), f32)
            kw[f"{name}_active"] = np.zeros((n_env, m), bool)
        for name in ("veh_s", "veh_yaw", "veh_speed", "veh_length", "veh_width", "veh_vdes"):
            kw[name] = np.zeros((n_env, n_veh), f32)
        for name in ("cyc_s", "cyc_d", "cyc_yaw", "cyc_speed", "cyc_vdes", "cyc_radius"):
            kw[name] = np.zeros((n_env, n_cyc), f32)
        return cls(**kw)

    @property
    def n_env(self) -> int:
        """E."""
        return int(self.env_seed.shape[0])

    def copy(self) -> TrafficState:
        """A deep copy."""
        return TrafficState(**{f.name: getattr(self, f.name).copy() for f in fields(self)})

    def vehicle_arrays(self) -> Vehicles:
        """The vehicle arrays, as the kernels take them."""
        return Vehicles(
            self.veh_lane, self.veh_s, self.veh_nchg, self.veh_pos, self.veh_yaw,
            self.veh_speed, self.veh_length, self.veh_width, self.veh_vdes, self.veh_active,
        )  # fmt: skip

    def cyclist_arrays(self) -> Cyclists:
        """The cyclist arrays, as the kernels take them."""
        return Cyclists(
            self.cyc_lane, self.cyc_s, self.cyc_nchg, self.cyc_d, self.cyc_pos, self.cyc_yaw,
            self.cyc_speed, self.cyc_vdes, self.cyc_radius, self.cyc_active,
        )  # fmt: skip

    def vehicle_boxes(self, height: float = VEHICLE_HEIGHT) -> np.ndarray:
        """Vehicles as sensor boxes [E, Mv, 6] (cx, cy, yaw, hl, hw, h); inactive: hl = 0."""
        out = np.zeros(self.veh_pos.shape[:2] + (6,), np.float32)
        act = self.veh_active
        out[..., 0:2] = self.veh_pos
        out[..., 2] = self.veh_yaw
        out[..., 3] = np.where(act, 0.5 * self.veh_length, 0.0)
        out[..., 4] = np.where(act, 0.5 * self.veh_width, 0.0)
        out[..., 5] = np.where(act, height, 0.0)
        return out

    def vehicle_velocity(self) -> np.ndarray:
        """World-frame velocities [E, Mv, 2] [m/s] (0 when inactive)."""
        v = np.where(self.veh_active, self.veh_speed, 0.0)
        return np.stack([v * np.cos(self.veh_yaw), v * np.sin(self.veh_yaw)], -1).astype(np.float32)

    def cyclist_discs(self, height: float = CYCLIST_HEIGHT) -> np.ndarray:
        """Cyclists as sensor discs [E, Mc, 4] (x, y, r, h); inactive: r = 0."""
        out = np.zeros(self.cyc_pos.shape[:2] + (4,), np.float32)
        act = self.cyc_active
        out[..., 0:2] = self.cyc_pos
        out[..., 2] = np.where(act, self.cyc_radius, 0.0)
        out[..., 3] = np.where(act, height, 0.0)
        return out

    def cyclist_velocity(self) -> np.ndarray:
        """World-frame velocities [E, Mc, 2] [m/s] (0 when inactive)."""
        v = np.where(self.cyc_active, self.cyc_speed, 0.0)
        return np.stack([v * np.cos(self.cyc_yaw), v * np.sin(self.cyc_yaw)], -1).astype(np.float32)


def _obstacles(arr: np.ndarray | None, n_env: int, width: int, name: str) -> np.ndarray:
    if arr is None:
        return np.zeros((n_env, 0, width), np.float32)
    arr = np.asarray(arr, dtype=np.float32)
    if arr.ndim != 3 or arr.shape[0] != n_env or arr.shape[2] != width:
        raise SensorDataError(f"{name} must have shape (E={n_env}, M, {width}), got {arr.shape}")
    return arr


def step_traffic(
    graph: LaneGraph,
    state: TrafficState,
    dt: float,
    boxes: np.ndarray | None = None,
    discs: np.ndarray | None = None,
    box_vel: np.ndarray | None = None,
    disc_vel: np.ndarray | None = None,
    vehicle_params: VehicleParams | np.ndarray | None = None,
    cyclist_params: CyclistParams | np.ndarray | None = None,
) -> None:
    """Advance all vehicles and cyclists of ``state`` by ``dt`` seconds, in place.

    :param boxes: other oriented boxes [E, Mb, 6] the traffic must not drive into
        (the robot, static obstacles); hl = 0 marks an unused slot.
    :param discs: other discs [E, Md, 4] (pedestrians); r = 0 marks an unused slot.
    :param box_vel: world velocities of the boxes [E, Mb, 2] [m/s] (None: standing).
    :param disc_vel: world velocities of the discs [E, Md, 2] [m/s] (None: standing).
    :param vehicle_params: parameters, or their packed ``as_array()`` (faster in a loop).

    Vehicles and cyclists see each other from ``state``; do not pass them again.
    """
    n_env = state.n_env
    boxes = _obstacles(boxes, n_env, 6, "boxes")
    discs = _obstacles(discs, n_env, 4, "discs")
    if box_vel is None:
        box_vel = np.zeros(boxes.shape[:2] + (2,), np.float32)
    if disc_vel is None:
        disc_vel = np.zeros(discs.shape[:2] + (2,), np.float32)
    vp = vehicle_params if vehicle_params is not None else VehicleParams()
    cp = cyclist_params if cyclist_params is not None else CyclistParams()
    if not isinstance(vp, np.ndarray):
        vp = vp.as_array()
    if not isinstance(cp, np.ndarray):
        cp = cp.as_array()
    if not (dt > 0.0 and math.isfinite(dt)):
        raise SensorDataError(f"dt must be a positive number of seconds, got {dt}")
    obst = Obstacles(
        boxes, np.asarray(box_vel, np.float32), discs, np.asarray(disc_vel, np.float32)
    )
    traffic_step(
        graph.arrays(), state.env_seed, float(dt), state.vehicle_arrays(),
        state.cyclist_arrays(), obst, vp, cp,
    )  # fmt: skip
