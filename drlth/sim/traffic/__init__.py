"""Vehicles (kinematic bicycle + IDM), cyclists and static obstacles on the lane graph.

Everything here works on the CSR lane graph of ``drlth.maps.TownMap``
(:class:`LaneGraph`) and the struct-of-arrays :class:`TrafficState`; the step
is one Numba kernel over E envs (:func:`step_traffic`). No torch.
"""

from drlth.sim.traffic.kernels import IdmCoefs, bicycle_step, idm_accel, traffic_step
from drlth.sim.traffic.lanes import CLASS_CYCLIST, CLASS_VEHICLE, LaneGraph, choose_successor
from drlth.sim.traffic.params import CyclistParams, VehicleParams
from drlth.sim.traffic.spawn import (
    LaneSpawn,
    cyclist_offset,
    spawn_cyclists,
    spawn_vehicles,
    write_env,
)
from drlth.sim.traffic.state import TrafficState, step_traffic
from drlth.sim.traffic.static import StaticParams, boxes_overlap, place_static_obstacles

__all__ = [
    "CLASS_CYCLIST",
    "CLASS_VEHICLE",
    "CyclistParams",
    "IdmCoefs",
    "LaneGraph",
    "LaneSpawn",
    "StaticParams",
    "TrafficState",
    "VehicleParams",
    "bicycle_step",
    "boxes_overlap",
    "choose_successor",
    "cyclist_offset",
    "idm_accel",
    "place_static_obstacles",
    "spawn_cyclists",
    "spawn_vehicles",
    "step_traffic",
    "traffic_step",
    "write_env",
]
