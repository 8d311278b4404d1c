"""Named groups of the arrays and parameters that the fused step kernel takes.

:func:`~drlth.sim.physics.physics_step` passes them on, as they are, to its per-env
stages: :func:`~drlth.sim.kernels.integrate_env`, :func:`~drlth.sim.kernels.robot_env`,
the traffic's ``traffic_env``, :func:`~drlth.sim.kernels.pack_primitives` and
:func:`~drlth.sim.kernels.goals_env` (these two :class:`~drlth.sim.world.World` also
calls, with groups it builds from its arrays).

Each group is a :class:`typing.NamedTuple`: Numba takes heterogeneous named tuples in
nopython mode, with ``cache=True`` (a ``jitclass`` could not be cached), and a kernel
reads a field by name (``peds.pos``) or unpacks the group in its
order. A new array is one field here and one line where the group is built, instead
of an edit at every definition and call of the kernels that pass it on. The crowd's and
the sensors' groups stand beside their kernels (:class:`~drlth.sim.crowd.orca.OrcaStep`,
:class:`~drlth.sim.sensors.rig.SensorArgs`). ``OrcaStep`` has one level of fields, with
prefixes for its parts, because it was written for a ``prange`` loop, which rebuilds a
named tuple from its fields and fails on a named tuple of named tuples; the step kernel
is serial now (:func:`drlth.sim.physics.run_chunks`), so nested groups compile:
``SensorArgs`` holds the sensors' own groups (the LiDAR's beams, the BEV and camera
tables, the map), which its kernels take as they are.

The fields keep the types the loose arguments had (Python floats are float64, ints
int64), so the kernels compile to the same code and compute the same bits. ``World``
builds each group in one place (``_ped_arrays``, ``_scene``, ``_step_params``;
``TrafficState.vehicle_arrays``, ``cyclist_arrays``), so every caller of a kernel passes
the same types and the kernel compiles once.

Shapes: E environments, Mp pedestrians, Mv vehicles, Mc cyclists, Ms static obstacles
per environment.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Robot(NamedTuple):
    """The robot of every environment during one step."""

    pose: np.ndarray  #: float64 [E, 3]: x, y [m], yaw [rad], world frame; in/out
    v_cmd: np.ndarray  #: float64 [E] commanded linear velocity [m/s]
    w_cmd: np.ndarray  #: float64 [E] commanded angular velocity [rad/s]
    half_length: float  #: [m]
    half_width: float  #: [m]
    height: float  #: [m]


class Pedestrians(NamedTuple):
    """The pedestrians [E, Mp, ...], in/out (``World``'s ``ped_*`` arrays)."""

    pos: np.ndarray  #: float32 [E, Mp, 2] [m]
    vel: np.ndarray  #: float32 [E, Mp, 2] [m/s]
    radius: np.ndarray  #: float32 [E, Mp] [m]
    active: np.ndarray  #: bool [E, Mp]
    blocked: np.ndarray  #: bool [E, Mp]: the last sub-step's move was refused
    goal: np.ndarray  #: float32 [E, Mp, 2] [m]
    home: np.ndarray  #: float32 [E, Mp, 2] [m]
    wander: np.ndarray  #: float32 [E, Mp] goal radius around home [m]
    standing: np.ndarray  #: bool [E, Mp]
    goal_count: np.ndarray  #: int64 [E, Mp] goal draws so far (the draws' counter)
    level: np.ndarray  #: uint8 [E, Mp] highest walk level allowed


class Vehicles(NamedTuple):
    """The vehicles [E, Mv] (``TrafficState``'s ``veh_*`` arrays), in/out."""

    lane: np.ndarray
    s: np.ndarray  #: arc length on the lane [m]
    nchg: np.ndarray  #: lane changes so far
    pos: np.ndarray  #: [E, Mv, 2] [m]
    yaw: np.ndarray  #: [rad]
    speed: np.ndarray  #: [m/s]
    length: np.ndarray  #: [m]
    width: np.ndarray  #: [m]
    vdes: np.ndarray  #: desired speed [m/s]
    active: np.ndarray


class Cyclists(NamedTuple):
    """The cyclists [E, Mc] (``TrafficState``'s ``cyc_*`` arrays), in/out."""

    lane: np.ndarray
    s: np.ndarray  #: arc length on the lane [m]
    nchg: np.ndarray  #: lane changes so far
    d: np.ndarray  #: lateral offset from the lane centre [m]
    pos: np.ndarray  #: [E, Mc, 2] [m]
    yaw: np.ndarray  #: [rad]
    speed: np.ndarray  #: [m/s]
    vdes: np.ndarray  #: desired speed [m/s]
    radius: np.ndarray  #: [m]
    active: np.ndarray


class LaneArrays(NamedTuple):
    """The lane graph's arrays (:meth:`LaneGraph.arrays
    <drlth.sim.traffic.lanes.LaneGraph.arrays>`), read only."""

    lane_offsets: np.ndarray
    lane_xy: np.ndarray
    lane_s: np.ndarray
    lane_yaw: np.ndarray
    lane_width: np.ndarray
    lane_length: np.ndarray
    succ_offsets: np.ndarray
    succ: np.ndarray


class Scene(NamedTuple):
    """What does not move during an episode: static obstacles and the two grids."""

    static_box: np.ndarray  #: float32 [E, Ms, 5]: cx, cy, yaw, hl, hw [m, rad]
    static_height: np.ndarray  #: float32 [E, Ms] [m]
    static_active: np.ndarray  #: bool [E, Ms]
    walkable: np.ndarray  #: uint8 [Y, X] walk levels (:mod:`drlth.sim.walkers`)
    drivable: np.ndarray  #: bool [Y, X]
    ox: float  #: grid origin x [m]
    oy: float  #: grid origin y [m]
    res: float  #: grid cell size [m]


class StepParams(NamedTuple):
    """The step's parameters, seeds and the traffic's parameter vectors."""

    n_sub: int  #: physics sub-steps per control step
    sub_dt: float  #: [s]
    ped_height: float  #: [m]
    goal_seed: np.ndarray  #: uint64 [E] seeds of the pedestrian goal draws
    goal_reach: float  #: a pedestrian has reached its goal within this [m]
    walk_mode: int  #: 0 road crowd, 1 CARLA-like sidewalk walkers
    cross_factor: float  #: share of walker legs that cross the road between crossings
    env_seed: np.ndarray  #: uint64 [E] seeds of the traffic's draws
    veh_height: float  #: [m]
    cyc_height: float  #: [m]
    vp: np.ndarray  #: float64 vehicle parameters (``VehicleParams.as_array``)
    cp: np.ndarray  #: float64 cyclist parameters (``CyclistParams.as_array``)


class StepBuffers(NamedTuple):
    """What the step writes besides the agents' state."""

    discs: np.ndarray  #: float32 [E, Mp + Mc, 4] sensor discs (x, y, radius, height)
    boxes: np.ndarray  #: float32 [E, Mv + Ms, 6] sensor boxes (cx, cy, yaw, hl, hw, h)
    #: float32 [E, 1 + Ms, 6] scratch: what the traffic sees besides itself (the robot
    #: box, then the static boxes), with velocities ``traffic_box_vel`` [E, 1 + Ms, 2]
    traffic_boxes: np.ndarray
    traffic_box_vel: np.ndarray
    collision: np.ndarray  #: int8 [E] first collision class of the step, in/out
    min_ped: np.ndarray  #: float64 [E] smallest pedestrian distance [m], in/out


class PhysicsArgs(NamedTuple):
    """The groups of one control step that :func:`~drlth.sim.physics.physics_step` takes
    as its first argument (``World._physics_groups``), each passed on as it is."""

    robot: Robot  #: in/out (the pose)
    peds: Pedestrians  #: in/out
    veh: Vehicles  #: in/out
    cyc: Cyclists  #: in/out
    lanes: LaneArrays  #: read only
    scene: Scene  #: read only
    params: StepParams  #: read only
    buf: StepBuffers  #: in/out
