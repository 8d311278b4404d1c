"""ORCA pedestrians: a batched Numba port of the RVO2 library's velocity step.

For every active agent i of every environment, in float32 like RVO2:

1. neighbours from the old state: the ``max_neighbors`` nearest active agents
   with squared distance below ``neighbor_dist**2`` (sorted by distance), and
   every obstacle edge that faces the agent within
   ``time_horizon_obst * max_speed + radius``, found through RVO2's obstacle
   k-d tree (built by :mod:`drlth.sim.crowd.obstacles`, walked by
   :mod:`drlth.sim.crowd.orca_obstacles`);
2. obstacle ORCA lines first (RVO2's cut-off line, legs, convex/foreign-leg
   rules, already-covered test: :mod:`drlth.sim.crowd.orca_obstacles`), then agent
   lines (:func:`_agent_line`). With
   :math:`\\mathbf{p} = \\mathbf{p}_j - \\mathbf{p}_i`,
   :math:`\\mathbf{v} = \\mathbf{v}_i - \\mathbf{v}_j` and horizon :math:`\\tau`,
   :math:`\\mathbf{w} = \\mathbf{v} - \\mathbf{p} / \\tau`; the smallest change
   :math:`\\mathbf{u}` that takes :math:`\\mathbf{v}` out of the truncated
   velocity obstacle is found on the cut-off circle or a leg (on the cut-off
   circle of the time step, :math:`1/\\Delta t`, when the agents already
   overlap), and the line passes through :math:`\\mathbf{v}_i + \\tfrac12
   \\mathbf{u}` with direction normal to :math:`\\mathbf{u}`;
3. the 2-D incremental linear program: the velocity closest to the preferred
   one inside the max-speed disc and left of every line; if infeasible, the
   3-D program that minimises the largest violation of the agent lines while
   keeping the obstacle lines hard (:mod:`drlth.sim.crowd.orca_lp`).

Additions for the simulator (they leave RVO2's result unchanged when unused):

- **external agents** (``ext_*``: the robot at index 0, vehicles, cyclists) are
  avoided but do not cooperate, so the pedestrian takes the whole change
  (line through :math:`\\mathbf{v}_i + \\mathbf{u}`). They have their own
  neighbour budget (``max_neighbors`` nearest within ``neighbor_dist``) so a
  dense crowd never hides the robot, and their lines come after the obstacle
  lines and before the pedestrian lines. ``ped_ignore_robot[e, i]`` makes
  pedestrian i blind to external agent 0.
- **coincident agents** with equal velocities make RVO2 divide 0 by 0 (NaN); here
  the pair separates along +x / -x by slot order instead.

Inactive slots are neither neighbours nor stepped: their new velocity is 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.errors import ConfigError, SensorDataError
from drlth.sim.crowd.obstacles import ObstacleSet, empty_obstacles
from drlth.sim.crowd.orca_lp import _FALSE, _HALF, _ONE, _TRUE, _ZERO, _lp2, _lp3
from drlth.sim.crowd.orca_obstacles import (
    MovingDisc,
    OrcaObstacles,
    _obstacle_lines,
    _obstacle_neighbors,
)


@dataclass(frozen=True)
class OrcaParams:
    """ORCA parameters shared by all pedestrians (RVO2's agent defaults).

    Defaults follow CrowdNav's ORCA humans except ``dt``, the simulator's
    control period.
    """

    neighbor_dist: float = 10.0
    """Agents closer than this are neighbours [m]."""
    max_neighbors: int = 10
    """At most this many nearest agents (and, separately, external agents)."""
    time_horizon: float = 5.0
    """ORCA time horizon against other agents [s]."""
    time_horizon_obst: float = 5.0
    """ORCA time horizon against static obstacles [s]."""
    dt: float = 0.1
    """Time step [s]; the cut-off of an already colliding pair is 1/dt."""

    def __post_init__(self) -> None:
        for name in ("neighbor_dist", "time_horizon", "time_horizon_obst", "dt"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ConfigError(f"OrcaParams.{name} must be a positive number, got {value}")
        if self.max_neighbors < 0:
            raise ConfigError(f"OrcaParams.max_neighbors must be >= 0, got {self.max_neighbors}")
        if self.dt > self.time_horizon or self.dt > self.time_horizon_obst:
            raise ConfigError(
                f"OrcaParams.dt={self.dt} must not exceed time_horizon={self.time_horizon} "
                f"or time_horizon_obst={self.time_horizon_obst}"
            )


class CrowdInputs(NamedTuple):
    """The inputs of a crowd model's step, by name (:func:`prepare_inputs` checks them), in
    the layouts of :func:`orca_velocities`: E environments, M pedestrians, Mx external
    agents (index 0: the robot)."""

    pos: np.ndarray  #: float32 [E, M, 2] [m]
    vel: np.ndarray  #: float32 [E, M, 2] [m/s]
    pref_vel: np.ndarray  #: float32 [E, M, 2] preferred velocities [m/s]
    radius: np.ndarray  #: float32 [E, M] [m]
    max_speed: np.ndarray  #: float32 [E, M] [m/s]
    active: np.ndarray  #: bool [E, M]
    obstacles: ObstacleSet  #: E rows
    ext_pos: np.ndarray  #: float32 [E, Mx, 2] [m]
    ext_vel: np.ndarray  #: float32 [E, Mx, 2] [m/s]
    ext_radius: np.ndarray  #: float32 [E, Mx] [m]
    ext_active: np.ndarray  #: bool [E, Mx]
    ped_ignore_robot: np.ndarray  #: bool [E, M] the pedestrian does not see external agent 0


class OrcaStep(NamedTuple):
    """The arguments of :func:`orca_env` after ``e``, by name (:meth:`build`). E
    environments, M pedestrians, Mx external agents, V obstacle vertices per environment.
    One level of fields: the step's parallel loop takes a named tuple, not a named tuple of
    named tuples."""

    # the cooperating agents (pedestrians), read only
    pos: np.ndarray  #: float32 [E, M, 2] [m]
    vel: np.ndarray  #: float32 [E, M, 2] old velocities [m/s]
    pref: np.ndarray  #: float32 [E, M, 2] preferred velocities [m/s]
    radius: np.ndarray  #: float32 [E, M] [m]
    max_speed: np.ndarray  #: float32 [E, M] [m/s]
    active: np.ndarray  #: bool [E, M]
    ignore_robot: np.ndarray  #: bool [E, M] the pedestrian does not see external agent 0
    # the non-cooperating agents (index 0: the robot)
    ext_pos: np.ndarray  #: float32 [E, Mx, 2] [m]
    ext_vel: np.ndarray  #: float32 [E, Mx, 2] [m/s]
    ext_radius: np.ndarray  #: float32 [E, Mx] [m]
    ext_active: np.ndarray  #: bool [E, Mx]
    # the static obstacles (:class:`~drlth.sim.crowd.obstacles.ObstacleSet`'s arrays)
    o_point: np.ndarray  #: float32 [E, V, 2]
    o_direction: np.ndarray  #: float32 [E, V, 2]
    o_next: np.ndarray  #: int32 [E, V]
    o_prev: np.ndarray  #: int32 [E, V]
    o_convex: np.ndarray  #: bool [E, V]
    o_count: np.ndarray  #: int32 [E]
    o_tree_edge: np.ndarray  #: int32 [E, V]
    o_tree_left: np.ndarray  #: int32 [E, V]
    o_tree_right: np.ndarray  #: int32 [E, V]
    # :class:`OrcaParams`, float32 like RVO2
    neighbor_dist: np.float32  #: [m]
    max_neighbors: int
    time_horizon: np.float32  #: [s]
    time_horizon_obst: np.float32  #: [s]
    dt: np.float32  #: [s]
    out: np.ndarray  #: float32 [E, M, 2] the new velocities (never ``vel``)
    # scratch (:func:`orca_scratch`), one row per env
    lines: np.ndarray  #: float32 [E, 2, V + 2 * max_neighbors + 1, 4] lines, projected lines
    nbi: np.ndarray  #: int64 [E, 2, max_neighbors + 1] agent, external neighbours
    nbd: np.ndarray  #: float32 [E, 2, max_neighbors + 1] their squared distances
    onb: np.ndarray  #: int64 [E, V + 1] obstacle neighbours
    onb_d: np.ndarray  #: float32 [E, V + 1] their squared distances
    stack: np.ndarray  #: int64 [E, 2 * V + 4, 2] the k-d tree walk's stack

    @classmethod
    def build(cls, inputs: CrowdInputs, params: OrcaParams, out: np.ndarray) -> OrcaStep:
        """The step's arguments: the arrays of ``inputs`` and of its obstacle set as the
        fields, ``params`` (its floats in float32, like RVO2), the output ``out``, and new
        scratch for its E envs."""
        i, o = inputs, inputs.obstacles
        mn = int(params.max_neighbors)
        return cls(
            i.pos, i.vel, i.pref_vel, i.radius, i.max_speed, i.active, i.ped_ignore_robot,
            i.ext_pos, i.ext_vel, i.ext_radius, i.ext_active,
            o.point, o.direction, o.next, o.prev, o.convex, o.count,
            o.tree_edge, o.tree_left, o.tree_right,
            np.float32(params.neighbor_dist), mn, np.float32(params.time_horizon),
            np.float32(params.time_horizon_obst), np.float32(params.dt), out,
            *orca_scratch(i.pos.shape[0], o.point.shape[1], mn),
        )  # fmt: skip


# ---------------------------------------------------------------------------
# Agent lines (the obstacle lines: drlth.sim.crowd.orca_obstacles)
# ---------------------------------------------------------------------------


@njit(cache=True)
def _agent_line(agent, other, inv_th, inv_dt, share, self_first, lines, k):
    """ORCA line of ``agent`` (p, v, r) against neighbour ``other`` (o, ov, o_r), both
    :class:`~drlth.sim.crowd.orca_obstacles.MovingDisc`, into lines[k]."""
    px, py, vx, vy, r = agent
    ox, oy, ovx, ovy, o_r = other
    rpx = ox - px
    rpy = oy - py
    rvx = vx - ovx
    rvy = vy - ovy
    dist_sq = rpx * rpx + rpy * rpy
    cr = r + o_r
    cr_sq = cr * cr
    if dist_sq > cr_sq:
        wx = rvx - inv_th * rpx
        wy = rvy - inv_th * rpy
        w_len_sq = wx * wx + wy * wy
        dot = wx * rpx + wy * rpy
        if dot < _ZERO and dot * dot > cr_sq * w_len_sq:
            # Project on the cut-off circle.
            w_len = np.sqrt(w_len_sq)
            inv = _ONE / w_len
            ux_ = wx * inv
            uy_ = wy * inv
            dx = uy_
            dy = -ux_
            m = cr * inv_th - w_len
            ux = m * ux_
            uy = m * uy_
        else:
            # Project on a leg.
            leg = np.sqrt(dist_sq - cr_sq)
            inv = _ONE / dist_sq
            if rpx * wy - rpy * wx > _ZERO:
                dx = (rpx * leg - rpy * cr) * inv
                dy = (rpx * cr + rpy * leg) * inv
            else:
                dx = -((rpx * leg + rpy * cr) * inv)
                dy = -((-rpx * cr + rpy * leg) * inv)
            m = rvx * dx + rvy * dy
            ux = m * dx - rvx
            uy = m * dy - rvy
    else:
        # Already overlapping: cut-off circle of one time step.
        wx = rvx - inv_dt * rpx
        wy = rvy - inv_dt * rpy
        w_len = np.sqrt(wx * wx + wy * wy)
        if w_len > _ZERO:
            inv = _ONE / w_len
            ux_ = wx * inv
            uy_ = wy * inv
        else:
            # Coincident with equal velocity: RVO2 yields NaN; separate along x.
            ux_ = _ONE if self_first else -_ONE
            uy_ = _ZERO
        dx = uy_
        dy = -ux_
        m = cr * inv_dt - w_len
        ux = m * ux_
        uy = m * uy_
    lines[k, 0] = dx
    lines[k, 1] = dy
    lines[k, 2] = vx + share * ux
    lines[k, 3] = vy + share * uy


# ---------------------------------------------------------------------------
# The batched step
# ---------------------------------------------------------------------------


def orca_scratch(n_env, n_vert, max_neighbors):
    """Scratch of :func:`orca_env` for ``n_env`` envs with ``n_vert`` obstacle vertices:
    (lines, nbi, nbd, onb, onb_d, stack), one row per env (never allocated per agent)."""
    mn = max(max_neighbors, 0)
    lines_all = np.empty((n_env, 2, n_vert + 2 * mn + 1, 4), np.float32)
    nbi_all = np.empty((n_env, 2, mn + 1), np.int64)
    nbd_all = np.empty((n_env, 2, mn + 1), np.float32)
    onb_all = np.empty((n_env, n_vert + 1), np.int64)
    onb_d_all = np.empty((n_env, n_vert + 1), np.float32)
    stack_all = np.empty((n_env, 2 * n_vert + 4, 2), np.int64)
    return lines_all, nbi_all, nbd_all, onb_all, onb_d_all, stack_all


@njit(cache=True)
def orca_env(e, c):
    """New velocities of environment ``e``'s pedestrians into ``c.out[e]``, ``c`` an
    :class:`OrcaStep` (:func:`_orca_kernel` for every env)."""
    pos, vel, pref, radius = c.pos, c.vel, c.pref, c.radius
    max_speed, active, ignore_robot = c.max_speed, c.active, c.ignore_robot
    ext_pos, ext_vel, ext_radius, ext_active = c.ext_pos, c.ext_vel, c.ext_radius, c.ext_active
    obst = OrcaObstacles(
        c.o_point, c.o_direction, c.o_next, c.o_prev, c.o_convex, c.o_count,
        c.o_tree_edge, c.o_tree_left, c.o_tree_right,
    )  # fmt: skip
    neighbor_dist, max_neighbors, dt = c.neighbor_dist, c.max_neighbors, c.dt
    time_horizon, time_horizon_obst = c.time_horizon, c.time_horizon_obst
    out = c.out
    n_agent = pos.shape[1]
    n_ext = ext_pos.shape[1]
    mn = max(max_neighbors, 0)
    nd_sq = neighbor_dist * neighbor_dist
    inv_th = _ONE / time_horizon
    inv_tho = _ONE / time_horizon_obst
    inv_dt = _ONE / dt
    lines = c.lines[e, 0]
    proj = c.lines[e, 1]
    nb = c.nbi[e, 0]
    nb_d = c.nbd[e, 0]
    xb = c.nbi[e, 1]
    xb_d = c.nbd[e, 1]
    onb = c.onb[e]
    onb_d = c.onb_d[e]
    stack = c.stack[e]
    for i in range(n_agent):
        if not active[e, i]:
            out[e, i, 0] = _ZERO
            out[e, i, 1] = _ZERO
            continue
        px = pos[e, i, 0]
        py = pos[e, i, 1]
        vx = vel[e, i, 0]
        vy = vel[e, i, 1]
        r = radius[e, i]
        vmax = max_speed[e, i]
        agent = MovingDisc(px, py, vx, vy, r)

        # Obstacle neighbours (RVO2: range = tau_obst * v_max + r).
        rng = time_horizon_obst * vmax + r
        n_onb = _obstacle_neighbors(e, px, py, rng * rng, obst, onb, onb_d, stack)
        n_lines = _obstacle_lines(e, agent, inv_tho, obst, onb, n_onb, lines)
        n_obst = n_lines

        # External agents: own budget, full responsibility.
        n_xb = 0
        if mn > 0:
            range_sq = nd_sq
            for k in range(n_ext):
                if not ext_active[e, k] or (k == 0 and ignore_robot[e, i]):
                    continue
                qx = px - ext_pos[e, k, 0]
                qy = py - ext_pos[e, k, 1]
                d = qx * qx + qy * qy
                if d < range_sq:
                    if n_xb < mn:
                        n_xb += 1
                    j = n_xb - 1
                    while j != 0 and d < xb_d[j - 1]:
                        xb[j] = xb[j - 1]
                        xb_d[j] = xb_d[j - 1]
                        j -= 1
                    xb[j] = k
                    xb_d[j] = d
                    if n_xb == mn:
                        range_sq = xb_d[n_xb - 1]
        for q in range(n_xb):
            k = xb[q]
            other = MovingDisc(
                ext_pos[e, k, 0], ext_pos[e, k, 1], ext_vel[e, k, 0], ext_vel[e, k, 1],
                ext_radius[e, k],
            )  # fmt: skip
            _agent_line(agent, other, inv_th, inv_dt, _ONE, _TRUE, lines, n_lines)
            n_lines += 1

        # Pedestrian neighbours (RVO2 Agent::insertAgentNeighbor, brute force).
        n_nb = 0
        if mn > 0:
            range_sq = nd_sq
            for k in range(n_agent):
                if k == i or not active[e, k]:
                    continue
                qx = px - pos[e, k, 0]
                qy = py - pos[e, k, 1]
                d = qx * qx + qy * qy
                if d < range_sq:
                    if n_nb < mn:
                        n_nb += 1
                    j = n_nb - 1
                    while j != 0 and d < nb_d[j - 1]:
                        nb[j] = nb[j - 1]
                        nb_d[j] = nb_d[j - 1]
                        j -= 1
                    nb[j] = k
                    nb_d[j] = d
                    if n_nb == mn:
                        range_sq = nb_d[n_nb - 1]
        for q in range(n_nb):
            k = nb[q]
            other = MovingDisc(pos[e, k, 0], pos[e, k, 1], vel[e, k, 0], vel[e, k, 1], radius[e, k])
            _agent_line(agent, other, inv_th, inv_dt, _HALF, i < k, lines, n_lines)
            n_lines += 1

        fail, rx, ry = _lp2(lines, n_lines, vmax, pref[e, i, 0], pref[e, i, 1], _FALSE)
        if fail < n_lines:
            rx, ry = _lp3(lines, n_lines, n_obst, fail, vmax, rx, ry, proj)
        out[e, i, 0] = rx
        out[e, i, 1] = ry


@njit(cache=True)
def _orca_kernel(c):
    # environments are independent. A serial loop: the world steps ORCA per env inside its
    # step kernel (drlth.sim.physics), this batched form serves direct calls and tests, and
    # a parallel kernel would only add its compile time.
    for e in range(c.pos.shape[0]):
        orca_env(e, c)


def _f32(name: str, arr, shape: tuple[int, ...]) -> np.ndarray:
    a = np.ascontiguousarray(arr, dtype=np.float32)
    if a.shape != shape:
        raise SensorDataError(f"{name} must have shape {shape}, got {a.shape}")
    return a


def _flag(name: str, arr, shape: tuple[int, ...]) -> np.ndarray:
    a = np.ascontiguousarray(arr, dtype=np.bool_)
    if a.shape != shape:
        raise SensorDataError(f"{name} must have shape {shape}, got {a.shape}")
    return a


def prepare_inputs(
    pos, vel, pref_vel, radius, max_speed, active, obstacles, ext_pos, ext_vel, ext_radius,
    ext_active, ped_ignore_robot,
):  # fmt: skip
    """Check shapes and make contiguous float32/bool arrays; fill the optional inputs.
    Returns them as a :class:`CrowdInputs`.

    Shared by every crowd model (see :data:`drlth.sim.crowd.CROWD_MODELS`).

    :raises SensorDataError: on an array of the wrong shape.
    """
    pos = np.ascontiguousarray(pos, dtype=np.float32)
    if pos.ndim != 3 or pos.shape[2] != 2:
        raise SensorDataError(f"pos must have shape (E, M, 2), got {pos.shape}")
    n_env, n_agent = pos.shape[:2]
    vel = _f32("vel", vel, (n_env, n_agent, 2))
    pref_vel = _f32("pref_vel", pref_vel, (n_env, n_agent, 2))
    radius = _f32("radius", radius, (n_env, n_agent))
    max_speed = _f32("max_speed", max_speed, (n_env, n_agent))
    active = _flag("active", active, (n_env, n_agent))
    if ext_pos is None:
        ext_pos = np.zeros((n_env, 0, 2), np.float32)
    ext_pos = np.ascontiguousarray(ext_pos, dtype=np.float32)
    if ext_pos.ndim != 3 or ext_pos.shape[0] != n_env or ext_pos.shape[2] != 2:
        raise SensorDataError(f"ext_pos must have shape ({n_env}, Mx, 2), got {ext_pos.shape}")
    n_ext = ext_pos.shape[1]
    ext_vel = _f32(
        "ext_vel", np.zeros((n_env, n_ext, 2)) if ext_vel is None else ext_vel, (n_env, n_ext, 2)
    )
    ext_radius = _f32(
        "ext_radius", np.zeros((n_env, n_ext)) if ext_radius is None else ext_radius,
        (n_env, n_ext),
    )  # fmt: skip
    ext_active = _flag(
        "ext_active", np.ones((n_env, n_ext)) if ext_active is None else ext_active,
        (n_env, n_ext),
    )  # fmt: skip
    ped_ignore_robot = _flag(
        "ped_ignore_robot",
        np.zeros((n_env, n_agent)) if ped_ignore_robot is None else ped_ignore_robot,
        (n_env, n_agent),
    )
    if obstacles is None:
        obstacles = empty_obstacles(n_env)
    if obstacles.num_envs != n_env:
        raise SensorDataError(f"obstacles cover {obstacles.num_envs} envs, the agents {n_env}")
    return CrowdInputs(
        pos, vel, pref_vel, radius, max_speed, active, obstacles, ext_pos, ext_vel, ext_radius,
        ext_active, ped_ignore_robot,
    )  # fmt: skip


def orca_velocities(
    pos: np.ndarray,
    vel: np.ndarray,
    pref_vel: np.ndarray,
    radius: np.ndarray,
    max_speed: np.ndarray,
    active: np.ndarray,
    params: OrcaParams,
    *,
    obstacles: ObstacleSet | None = None,
    ext_pos: np.ndarray | None = None,
    ext_vel: np.ndarray | None = None,
    ext_radius: np.ndarray | None = None,
    ext_active: np.ndarray | None = None,
    ped_ignore_robot: np.ndarray | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """New ORCA velocities of every pedestrian of E environments (RVO2 ``doStep``).

    :param pos: [E, M, 2] positions [m]. :param vel: [E, M, 2] velocities [m/s].
    :param pref_vel: [E, M, 2] preferred velocities [m/s].
    :param radius: [E, M] radii [m]. :param max_speed: [E, M] speed limits [m/s].
    :param active: [E, M] bool; inactive slots are ignored and get velocity 0.
    :param params: shared :class:`OrcaParams`.
    :param obstacles: static obstacles from :func:`build_obstacles` (E rows).
    :param ext_pos: [E, Mx, 2] non-cooperating agents (index 0: the robot).
    :param ext_vel: [E, Mx, 2] their velocities (default 0).
    :param ext_radius: [E, Mx] their radii (default 0).
    :param ext_active: [E, Mx] bool (default all True).
    :param ped_ignore_robot: [E, M] bool: the pedestrian does not see ext 0.
    :param out: optional float32 [E, M, 2] buffer to write into.
    :return: float32 [E, M, 2] new velocities; positions are left to the caller.
    """
    inputs = prepare_inputs(
        pos, vel, pref_vel, radius, max_speed, active, obstacles, ext_pos, ext_vel, ext_radius,
        ext_active, ped_ignore_robot,
    )  # fmt: skip
    pos, vel = inputs.pos, inputs.vel
    result = out
    if out is not None and out.shape != pos.shape:
        raise SensorDataError(f"out must have shape {pos.shape}, got {out.shape}")
    if (
        out is None
        or out.dtype != np.float32
        or not out.flags.c_contiguous
        or np.may_share_memory(out, vel)
        or np.may_share_memory(out, pos)
    ):
        # Every agent must see its neighbours' old velocities: never write in place.
        out = np.empty_like(pos)
    _orca_kernel(OrcaStep.build(inputs, params, out))
    if result is not None and result is not out:
        result[...] = out
        return result
    return out


def orca_step(
    pos: np.ndarray,
    vel: np.ndarray,
    pref_vel: np.ndarray,
    radius: np.ndarray,
    max_speed: np.ndarray,
    active: np.ndarray,
    params: OrcaParams,
    **kwargs,
) -> tuple[np.ndarray, np.ndarray]:
    """One full RVO2 step: new velocities, then ``p += v dt`` (float32).

    Takes the same arguments as :func:`orca_velocities`.

    :return: (new positions [E, M, 2], new velocities [E, M, 2]); inactive slots
        keep their position.
    """
    new_vel = orca_velocities(pos, vel, pref_vel, radius, max_speed, active, params, **kwargs)
    new_pos = np.asarray(pos, dtype=np.float32) + new_vel * np.float32(params.dt)
    return new_pos, new_vel
