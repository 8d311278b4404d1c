"""ORCA against static obstacles: RVO2's obstacle neighbours and obstacle ORCA lines.

:func:`_obstacle_neighbors` walks an environment's obstacle k-d tree
(:class:`~drlth.sim.crowd.obstacles.ObstacleSet`) for the edges that face the agent
within range, in RVO2's visiting order and sorted by distance; :func:`_obstacle_lines`
turns them into ORCA lines (RVO2's cut-off line, legs, convex/foreign-leg rules,
already-covered test), in the line layout of :mod:`drlth.sim.crowd.orca_lp`. Called per
agent by :func:`drlth.sim.crowd.orca.orca_env`, before the agent lines.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.sim.crowd.obstacles import RVO_EPSILON, left_of
from drlth.sim.crowd.orca_lp import _HALF, _ONE, _ZERO

_INF = np.float32(np.inf)


class MovingDisc(NamedTuple):
    """An agent as its ORCA lines see it (float32, like RVO2)."""

    px: np.float32  #: position x [m]
    py: np.float32  #: position y [m]
    vx: np.float32  #: velocity x [m/s]
    vy: np.float32  #: velocity y [m/s]
    r: np.float32  #: radius [m]


class OrcaObstacles(NamedTuple):
    """The :class:`~drlth.sim.crowd.obstacles.ObstacleSet` arrays ORCA reads (E
    environments, V vertices; ``OrcaStep``'s ``o_*`` fields), read only."""

    point: np.ndarray  #: float32 [E, V, 2] vertex position [m]
    direction: np.ndarray  #: float32 [E, V, 2] unit direction of the outgoing edge
    next: np.ndarray  #: int32 [E, V] next vertex
    prev: np.ndarray  #: int32 [E, V] previous vertex
    convex: np.ndarray  #: bool [E, V] convex at the vertex
    count: np.ndarray  #: int32 [E] vertices (= k-d tree nodes) per env
    tree_edge: np.ndarray  #: int32 [E, V] edge held by each k-d tree node
    tree_left: np.ndarray  #: int32 [E, V] left child node, -1: none
    tree_right: np.ndarray  #: int32 [E, V] right child node, -1: none


@njit(cache=True)
def _obstacle_lines(e, agent, inv_tho, obst, nb, n_nb, lines):
    """RVO2's obstacle ORCA lines of ``agent`` (a :class:`MovingDisc`) for its sorted
    obstacle neighbours ``nb[:n_nb]`` in env ``e`` of ``obst`` (an :class:`OrcaObstacles`),
    into ``lines``; returns the count."""
    px, py, vx, vy, r = agent
    o_pt, o_dir, o_next, o_prev, o_convex = obst[:5]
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
def _obstacle_neighbors(e, px, py, range_sq, obst, nb, nb_d, stack):
    """RVO2's obstacle k-d tree query of env ``e`` of ``obst`` (an :class:`OrcaObstacles`)
    around (px, py), in its visiting order; returns the count.

    ``nb`` receives edge ids sorted by squared distance (stable, as RVO2's
    insertion sort), ``nb_d`` the distances; ``stack`` is scratch.
    """
    o_pt, o_next = obst.point, obst.next
    t_edge, t_left, t_right = obst.tree_edge, obst.tree_left, obst.tree_right
    n_nodes = obst.count[e]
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
