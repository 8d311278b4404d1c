"""ORCA pedestrians: a batched Numba port of the RVO2 library's velocity step.

For every active agent i of every environment, in float32 like RVO2:

1. neighbours from the old state: the ``max_neighbors`` nearest active agents
   with squared distance below ``neighbor_dist**2`` (sorted by distance), and
   every obstacle edge that faces the agent within
   ``time_horizon_obst * max_speed + radius``, found through RVO2's obstacle
   k-d tree (see :mod:`drlth.sim.crowd.obstacles`);
2. obstacle ORCA lines first (RVO2's cut-off line, legs, convex/foreign-leg
   rules, already-covered test), then agent lines. With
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
   keeping the obstacle lines hard.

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
from drlth.sim.crowd.obstacles import RVO_EPSILON, ObstacleSet, empty_obstacles, left_of

_ZERO = np.float32(0.0)
_HALF = np.float32(0.5)
_ONE = np.float32(1.0)
_INF = np.float32(np.inf)
# flags passed to the LP and line helpers: numpy booleans, not literals (a literal True
# and False would compile each helper twice)
_TRUE = np.bool_(True)
_FALSE = np.bool_(False)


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
    def build(
        cls,
        pos, vel, pref, radius, max_speed, active, ignore_robot,
        ext_pos, ext_vel, ext_radius, ext_active,
        obstacles: ObstacleSet, params: OrcaParams, out: np.ndarray,
    ) -> OrcaStep:  # fmt: skip
        """The step's arguments (arrays as the fields), with new scratch for its E envs."""
        o = obstacles
        mn = int(params.max_neighbors)
        return cls(
            pos, vel, pref, radius, max_speed, active, ignore_robot,
            ext_pos, ext_vel, ext_radius, ext_active,
            o.point, o.direction, o.next, o.prev, o.convex, o.count,
            o.tree_edge, o.tree_left, o.tree_right,
            np.float32(params.neighbor_dist), mn, np.float32(params.time_horizon),
            np.float32(params.time_horizon_obst), np.float32(params.dt), out,
            *orca_scratch(pos.shape[0], o.point.shape[1], mn),
        )  # fmt: skip


# ---------------------------------------------------------------------------
# Linear programs (RVO2 Agent.cc: linearProgram1/2/3). Lines are rows of a
# float32 [L, 4] array: direction x, y, point x, y. The feasible side of a line
# is on the left of its direction.
# ---------------------------------------------------------------------------


@njit(cache=True)
def _lp1(lines, line_no, radius, opt_x, opt_y, direction_opt):
    """1-D program on line ``line_no`` bounded by the earlier lines and the disc."""
    dx = lines[line_no, 0]
    dy = lines[line_no, 1]
    px = lines[line_no, 2]
    py = lines[line_no, 3]
    dot = px * dx + py * dy
    disc = dot * dot + radius * radius - (px * px + py * py)
    if disc < _ZERO:
        return False, _ZERO, _ZERO
    sq = np.sqrt(disc)
    t_left = -dot - sq
    t_right = -dot + sq
    for i in range(line_no):
        ddx = lines[i, 0]
        ddy = lines[i, 1]
        denom = dx * ddy - dy * ddx
        numer = ddx * (py - lines[i, 3]) - ddy * (px - lines[i, 2])
        if abs(denom) <= RVO_EPSILON:
            if numer < _ZERO:
                return False, _ZERO, _ZERO
            continue
        t = numer / denom
        if denom >= _ZERO:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return False, _ZERO, _ZERO
    if direction_opt:
        if opt_x * dx + opt_y * dy > _ZERO:
            return True, px + t_right * dx, py + t_right * dy
        return True, px + t_left * dx, py + t_left * dy
    t = dx * (opt_x - px) + dy * (opt_y - py)
    if t < t_left:
        return True, px + t_left * dx, py + t_left * dy
    if t > t_right:
        return True, px + t_right * dx, py + t_right * dy
    return True, px + t * dx, py + t * dy


@njit(cache=True)
def _lp2(lines, n_lines, radius, opt_x, opt_y, direction_opt):
    """2-D program; returns (index of the failing line or n_lines, x, y)."""
    if direction_opt:
        rx = opt_x * radius
        ry = opt_y * radius
    elif opt_x * opt_x + opt_y * opt_y > radius * radius:
        inv = _ONE / np.sqrt(opt_x * opt_x + opt_y * opt_y)
        rx = (opt_x * inv) * radius
        ry = (opt_y * inv) * radius
    else:
        rx = opt_x
        ry = opt_y
    for i in range(n_lines):
        if lines[i, 0] * (lines[i, 3] - ry) - lines[i, 1] * (lines[i, 2] - rx) > _ZERO:
            ok, nx, ny = _lp1(lines, i, radius, opt_x, opt_y, direction_opt)
            if not ok:
                return i, rx, ry
            rx = nx
            ry = ny
    return n_lines, rx, ry


@njit(cache=True)
def _lp3(lines, n_lines, n_obst, begin, radius, rx, ry, proj):
    """3-D fallback: minimise the worst violation of the agent lines."""
    distance = _ZERO
    for i in range(begin, n_lines):
        dix = lines[i, 0]
        diy = lines[i, 1]
        pix = lines[i, 2]
        piy = lines[i, 3]
        if dix * (piy - ry) - diy * (pix - rx) > distance:
            for k in range(n_obst):
                proj[k, 0] = lines[k, 0]
                proj[k, 1] = lines[k, 1]
                proj[k, 2] = lines[k, 2]
                proj[k, 3] = lines[k, 3]
            n_proj = n_obst
            for j in range(n_obst, i):
                djx = lines[j, 0]
                djy = lines[j, 1]
                pjx = lines[j, 2]
                pjy = lines[j, 3]
                det = dix * djy - diy * djx
                if abs(det) <= RVO_EPSILON:
                    if dix * djx + diy * djy > _ZERO:
                        continue
                    qx = _HALF * (pix + pjx)
                    qy = _HALF * (piy + pjy)
                else:
                    s = (djx * (piy - pjy) - djy * (pix - pjx)) / det
                    qx = pix + s * dix
                    qy = piy + s * diy
                ex = djx - dix
                ey = djy - diy
                inv = _ONE / np.sqrt(ex * ex + ey * ey)
                proj[n_proj, 0] = ex * inv
                proj[n_proj, 1] = ey * inv
                proj[n_proj, 2] = qx
                proj[n_proj, 3] = qy
                n_proj += 1
            fail, nx, ny = _lp2(proj, n_proj, radius, -diy, dix, _TRUE)
            if fail >= n_proj:
                rx = nx
                ry = ny
            # else: floating-point trouble; RVO2 keeps the previous result.
            distance = dix * (piy - ry) - diy * (pix - rx)
    return rx, ry


# ---------------------------------------------------------------------------
# Lines
# ---------------------------------------------------------------------------


@njit(cache=True)
def _agent_line(
    px, py, vx, vy, r, ox, oy, ovx, ovy, o_r, inv_th, inv_dt, share, self_first, lines, k
):  # fmt: skip
    """ORCA line of agent (p, v, r) against neighbour (o, ov, o_r) into lines[k]."""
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


@njit(cache=True)
def _obstacle_lines(
    e, px, py, vx, vy, r, inv_tho, o_pt, o_dir, o_next, o_prev, o_convex, nb, n_nb, lines
):  # fmt: skip
    """RVO2's obstacle ORCA lines for the sorted obstacle neighbours; returns the count."""
    n_lines = 0
    r_sq = r * r
    for idx in range(n_nb):
        ob1 = nb[idx]
        ob2 = o_next[e, ob1]
        rp1x = o_pt[e, ob1, 0] - px
        rp1y = o_pt[e, ob1, 1] - py
        rp2x = o_pt[e, ob2, 0] - px
        rp2y = o_pt[e, ob2, 1] - py
        covered = False
        for j in range(n_lines):
            ldx = lines[j, 0]
            ldy = lines[j, 1]
            ax = inv_tho * rp1x - lines[j, 2]
            ay = inv_tho * rp1y - lines[j, 3]
            bx = inv_tho * rp2x - lines[j, 2]
            by = inv_tho * rp2y - lines[j, 3]
            if (ax * ldy - ay * ldx) - inv_tho * r >= -RVO_EPSILON and (
                bx * ldy - by * ldx
            ) - inv_tho * r >= -RVO_EPSILON:
                covered = True
                break
        if covered:
            continue
        dist_sq1 = rp1x * rp1x + rp1y * rp1y
        dist_sq2 = rp2x * rp2x + rp2y * rp2y
        ovx = o_pt[e, ob2, 0] - o_pt[e, ob1, 0]
        ovy = o_pt[e, ob2, 1] - o_pt[e, ob1, 1]
        s = ((-rp1x) * ovx + (-rp1y) * ovy) / (ovx * ovx + ovy * ovy)
        qx = -rp1x - s * ovx
        qy = -rp1y - s * ovy
        dist_sq_line = qx * qx + qy * qy

        if s < _ZERO and dist_sq1 <= r_sq:
            # Collision with the left vertex; ignored when non-convex.
            if o_convex[e, ob1]:
                inv = _ONE / np.sqrt(dist_sq1)
                lines[n_lines, 0] = -rp1y * inv
                lines[n_lines, 1] = rp1x * inv
                lines[n_lines, 2] = _ZERO
                lines[n_lines, 3] = _ZERO
                n_lines += 1
            continue
        if s > _ONE and dist_sq2 <= r_sq:
            # Collision with the right vertex; the next edge handles it unless convex.
            if o_convex[e, ob2] and rp2x * o_dir[e, ob2, 1] - rp2y * o_dir[e, ob2, 0] >= _ZERO:
                inv = _ONE / np.sqrt(dist_sq2)
                lines[n_lines, 0] = -rp2y * inv
                lines[n_lines, 1] = rp2x * inv
                lines[n_lines, 2] = _ZERO
                lines[n_lines, 3] = _ZERO
                n_lines += 1
            continue
        if s >= _ZERO and s <= _ONE and dist_sq_line <= r_sq:
            # Collision with the edge.
            lines[n_lines, 0] = -o_dir[e, ob1, 0]
            lines[n_lines, 1] = -o_dir[e, ob1, 1]
            lines[n_lines, 2] = _ZERO
            lines[n_lines, 3] = _ZERO
            n_lines += 1
            continue

        # No collision: legs (both from one vertex when seen obliquely).
        if s < _ZERO and dist_sq_line <= r_sq:
            if not o_convex[e, ob1]:
                continue
            ob2 = ob1
            leg1 = np.sqrt(dist_sq1 - r_sq)
            inv = _ONE / dist_sq1
            llx = (rp1x * leg1 - rp1y * r) * inv
            lly = (rp1x * r + rp1y * leg1) * inv
            rlx = (rp1x * leg1 + rp1y * r) * inv
            rly = (-rp1x * r + rp1y * leg1) * inv
        elif s > _ONE and dist_sq_line <= r_sq:
            if not o_convex[e, ob2]:
                continue
            ob1 = ob2
            leg2 = np.sqrt(dist_sq2 - r_sq)
            inv = _ONE / dist_sq2
            llx = (rp2x * leg2 - rp2y * r) * inv
            lly = (rp2x * r + rp2y * leg2) * inv
            rlx = (rp2x * leg2 + rp2y * r) * inv
            rly = (-rp2x * r + rp2y * leg2) * inv
        else:
            if o_convex[e, ob1]:
                leg1 = np.sqrt(dist_sq1 - r_sq)
                inv = _ONE / dist_sq1
                llx = (rp1x * leg1 - rp1y * r) * inv
                lly = (rp1x * r + rp1y * leg1) * inv
            else:
                llx = -o_dir[e, ob1, 0]
                lly = -o_dir[e, ob1, 1]
            if o_convex[e, ob2]:
                leg2 = np.sqrt(dist_sq2 - r_sq)
                inv = _ONE / dist_sq2
                rlx = (rp2x * leg2 + rp2y * r) * inv
                rly = (-rp2x * r + rp2y * leg2) * inv
            else:
                rlx = o_dir[e, ob1, 0]
                rly = o_dir[e, ob1, 1]

        # A leg of a convex vertex never points into the neighbouring edge.
        left_nb = o_prev[e, ob1]
        left_foreign = False
        right_foreign = False
        if o_convex[e, ob1] and llx * (-o_dir[e, left_nb, 1]) - lly * (-o_dir[e, left_nb, 0]) >= (
            _ZERO
        ):
            llx = -o_dir[e, left_nb, 0]
            lly = -o_dir[e, left_nb, 1]
            left_foreign = True
        if o_convex[e, ob2] and rlx * o_dir[e, ob2, 1] - rly * o_dir[e, ob2, 0] <= _ZERO:
            rlx = o_dir[e, ob2, 0]
            rly = o_dir[e, ob2, 1]
            right_foreign = True

        lcx = inv_tho * (o_pt[e, ob1, 0] - px)
        lcy = inv_tho * (o_pt[e, ob1, 1] - py)
        rcx = inv_tho * (o_pt[e, ob2, 0] - px)
        rcy = inv_tho * (o_pt[e, ob2, 1] - py)
        cvx = rcx - lcx
        cvy = rcy - lcy
        cv_sq = cvx * cvx + cvy * cvy
        # An edge shorter than float32 resolves at the agent's distance (a k-d tree cut
        # next to a vertex, or a short input edge, near coordinate 0) has both ends at one
        # point of velocity space: it is seen as that vertex, as RVO2's obstacle1 ==
        # obstacle2 (RVO2 would divide 0 by 0 here).
        same = ob1 == ob2 or cv_sq == _ZERO
        if same:
            t = _HALF
        else:
            t = ((vx - lcx) * cvx + (vy - lcy) * cvy) / cv_sq
        t_left = (vx - lcx) * llx + (vy - lcy) * lly
        t_right = (vx - rcx) * rlx + (vy - rcy) * rly

        if (t < _ZERO and t_left < _ZERO) or (same and t_left < _ZERO and t_right < _ZERO):
            # Project on the left cut-off circle.
            wx = vx - lcx
            wy = vy - lcy
            inv = _ONE / np.sqrt(wx * wx + wy * wy)
            ux_ = wx * inv
            uy_ = wy * inv
            lines[n_lines, 0] = uy_
            lines[n_lines, 1] = -ux_
            lines[n_lines, 2] = lcx + (r * inv_tho) * ux_
            lines[n_lines, 3] = lcy + (r * inv_tho) * uy_
            n_lines += 1
            continue
        if t > _ONE and t_right < _ZERO:
            # Project on the right cut-off circle.
            wx = vx - rcx
            wy = vy - rcy
            inv = _ONE / np.sqrt(wx * wx + wy * wy)
            ux_ = wx * inv
            uy_ = wy * inv
            lines[n_lines, 0] = uy_
            lines[n_lines, 1] = -ux_
            lines[n_lines, 2] = rcx + (r * inv_tho) * ux_
            lines[n_lines, 3] = rcy + (r * inv_tho) * uy_
            n_lines += 1
            continue

        if t < _ZERO or t > _ONE or same:
            d_cut = _INF
        else:
            ax = vx - (lcx + t * cvx)
            ay = vy - (lcy + t * cvy)
            d_cut = ax * ax + ay * ay
        if t_left < _ZERO:
            d_left = _INF
        else:
            ax = vx - (lcx + t_left * llx)
            ay = vy - (lcy + t_left * lly)
            d_left = ax * ax + ay * ay
        if t_right < _ZERO:
            d_right = _INF
        else:
            ax = vx - (rcx + t_right * rlx)
            ay = vy - (rcy + t_right * rly)
            d_right = ax * ax + ay * ay

        if d_cut <= d_left and d_cut <= d_right:
            # Project on the cut-off line.
            dx = -o_dir[e, ob1, 0]
            dy = -o_dir[e, ob1, 1]
            lines[n_lines, 0] = dx
            lines[n_lines, 1] = dy
            lines[n_lines, 2] = lcx + (r * inv_tho) * (-dy)
            lines[n_lines, 3] = lcy + (r * inv_tho) * dx
            n_lines += 1
            continue
        if d_left <= d_right:
            if left_foreign:
                continue
            lines[n_lines, 0] = llx
            lines[n_lines, 1] = lly
            lines[n_lines, 2] = lcx + (r * inv_tho) * (-lly)
            lines[n_lines, 3] = lcy + (r * inv_tho) * llx
            n_lines += 1
            continue
        if right_foreign:
            continue
        dx = -rlx
        dy = -rly
        lines[n_lines, 0] = dx
        lines[n_lines, 1] = dy
        lines[n_lines, 2] = rcx + (r * inv_tho) * (-dy)
        lines[n_lines, 3] = rcy + (r * inv_tho) * dx
        n_lines += 1
    return n_lines


@njit(cache=True)
def _obstacle_neighbors(
    e, px, py, range_sq, o_pt, o_next, t_edge, t_left, t_right, n_nodes, nb, nb_d, stack
):  # fmt: skip
    """RVO2's obstacle k-d tree query, in its visiting order; returns the count.

    ``nb`` receives edge ids sorted by squared distance (stable, as RVO2's
    insertion sort), ``nb_d`` the distances.
    """
    if n_nodes == 0:
        return 0
    count = 0
    sp = 0
    stack[0, 0] = 0
    stack[0, 1] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack[sp, 0]
        phase = stack[sp, 1]
        ob1 = t_edge[e, node]
        ob2 = o_next[e, ob1]
        ax = o_pt[e, ob1, 0]
        ay = o_pt[e, ob1, 1]
        bx = o_pt[e, ob2, 0]
        by = o_pt[e, ob2, 1]
        agent_left = left_of(ax, ay, bx, by, px, py)
        near = t_left[e, node] if agent_left >= _ZERO else t_right[e, node]
        far = t_right[e, node] if agent_left >= _ZERO else t_left[e, node]
        if phase == 0:
            stack[sp, 0] = node
            stack[sp, 1] = 1
            sp += 1
            if near >= 0:
                stack[sp, 0] = near
                stack[sp, 1] = 0
                sp += 1
            continue
        ex = bx - ax
        ey = by - ay
        len_sq = ex * ex + ey * ey
        # an edge whose float32 length squared is 0 (a kd-tree split within ~1e-19 m of a
        # vertex) is a point, not a line: skip it (RVO2 would divide 0 by 0 here)
        dist_sq_line = agent_left * agent_left / len_sq if len_sq > _ZERO else range_sq
        if dist_sq_line < range_sq:
            if agent_left < _ZERO:
                # RVO2 Agent::insertObstacleNeighbor.
                r = ((px - ax) * ex + (py - ay) * ey) / len_sq
                if r < _ZERO:
                    qx = px - ax
                    qy = py - ay
                elif r > _ONE:
                    qx = px - bx
                    qy = py - by
                else:
                    qx = px - (ax + r * ex)
                    qy = py - (ay + r * ey)
                d = qx * qx + qy * qy
                if d < range_sq:
                    i = count
                    count += 1
                    while i != 0 and d < nb_d[i - 1]:
                        nb[i] = nb[i - 1]
                        nb_d[i] = nb_d[i - 1]
                        i -= 1
                    nb[i] = ob1
                    nb_d[i] = d
            if far >= 0:
                stack[sp, 0] = far
                stack[sp, 1] = 0
                sp += 1
    return count


# ---------------------------------------------------------------------------
# The batched step
# ---------------------------------------------------------------------------


@njit(cache=True)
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
    o_pt, o_dir, o_next, o_prev = c.o_point, c.o_direction, c.o_next, c.o_prev
    o_convex, o_count = c.o_convex, c.o_count
    t_edge, t_left, t_right = c.o_tree_edge, c.o_tree_left, c.o_tree_right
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

        # Obstacle neighbours (RVO2: range = tau_obst * v_max + r).
        rng = time_horizon_obst * vmax + r
        n_onb = _obstacle_neighbors(
            e, px, py, rng * rng, o_pt, o_next, t_edge, t_left, t_right, o_count[e],
            onb, onb_d, stack,
        )  # fmt: skip
        n_lines = _obstacle_lines(
            e, px, py, vx, vy, r, inv_tho, o_pt, o_dir, o_next, o_prev, o_convex,
            onb, n_onb, lines,
        )  # fmt: skip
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
            _agent_line(
                px, py, vx, vy, r, ext_pos[e, k, 0], ext_pos[e, k, 1], ext_vel[e, k, 0],
                ext_vel[e, k, 1], ext_radius[e, k], inv_th, inv_dt, _ONE, _TRUE, lines,
                n_lines,
            )  # fmt: skip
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
            _agent_line(
                px, py, vx, vy, r, pos[e, k, 0], pos[e, k, 1], vel[e, k, 0], vel[e, k, 1],
                radius[e, k], inv_th, inv_dt, _HALF, i < k, lines, n_lines,
            )  # fmt: skip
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
    return (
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
    (pos, vel, pref_vel, radius, max_speed, active, obstacles, ext_pos, ext_vel, ext_radius,
     ext_active, ped_ignore_robot) = prepare_inputs(
        pos, vel, pref_vel, radius, max_speed, active, obstacles, ext_pos, ext_vel, ext_radius,
        ext_active, ped_ignore_robot,
    )  # fmt: skip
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
    _orca_kernel(
        OrcaStep.build(
            pos, vel, pref_vel, radius, max_speed, active, ped_ignore_robot,
            ext_pos, ext_vel, ext_radius, ext_active, obstacles, params, out,
        )
    )  # fmt: skip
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
