"""Social-force pedestrians (Helbing-Molnar relaxation, Moussaid et al. 2009 repulsion).

The acceleration of pedestrian i is

.. math::

    \\dot{\\mathbf{v}}_i = \\frac{\\mathbf{v}^0_i - \\mathbf{v}_i}{\\tau}
        + \\sum_j \\mathbf{f}_{ij} + \\sum_W \\mathbf{f}_{iW}

with the preferred velocity :math:`\\mathbf{v}^0_i` and the relaxation time
:math:`\\tau` (0.5 s). The pedestrian term follows Moussaid et al. (2009), as in
PySocialForce: with :math:`\\mathbf{e}_{ij}` the unit vector from i to j,
:math:`\\mathbf{D}_{ij} = \\lambda (\\mathbf{v}_i - \\mathbf{v}_j) + \\mathbf{e}_{ij}`,
:math:`\\mathbf{t}_{ij} = \\mathbf{D}_{ij} / |\\mathbf{D}_{ij}|`, its left normal
:math:`\\mathbf{n}_{ij}`, :math:`B = \\gamma |\\mathbf{D}_{ij}|` and
:math:`\\theta` the signed angle from :math:`\\mathbf{t}_{ij}` to
:math:`\\mathbf{e}_{ij}`,

.. math::

    \\mathbf{f}_{ij} = -A e^{-d_{ij}/B} \\left[ e^{-(n' B \\theta)^2} \\mathbf{t}_{ij}
        + \\operatorname{sign}(\\theta)\\, e^{-(n B \\theta)^2} \\mathbf{n}_{ij} \\right].

Unlike PySocialForce, :math:`d_{ij}` is the gap between the two discs
(centre distance minus both radii), so the force grows as bodies, not centres,
approach. Obstacles push with :math:`A_W e^{-d_{iW}/\\sigma}` away from the
nearest point of each polygon, :math:`d_{iW}` again the gap to the body.

Integration over one step ``dt``: the relaxation term exactly
(:math:`\\mathbf{v}^0 + (\\mathbf{v} - \\mathbf{v}^0) e^{-\\Delta t/\\tau}`), the
other forces by explicit Euler; the speed is clipped to ``max_speed``. Then a
non-penetration guard: along the line to each neighbour the pedestrian closes at
most its share (1/2 against a pedestrian, all against an external agent or an
obstacle) of the current gap per step, and backs away by that share when
already overlapping. The guard is applied neighbour by neighbour, which makes
it approximate in a dense jam, but pairs never get driven into each other as
plain social force does.

External agents (``ext_*``, index 0 the robot) repel pedestrians with the same
pedestrian force; ``ped_ignore_robot`` hides ext 0 from a pedestrian.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.errors import ConfigError, SensorDataError
from drlth.sim.crowd.obstacles import ObstacleSet
from drlth.sim.crowd.orca import prepare_inputs

_GUARD_PASSES = 3  # sweeps of the sequential non-penetration projection


@dataclass(frozen=True)
class SocialForceParams:
    """Social-force parameters (PySocialForce defaults, see REFERENCES.md)."""

    tau: float = 0.5
    """Relaxation time towards the preferred velocity [s]."""
    ped_factor: float = 5.1
    """Pedestrian repulsion strength A [m/s^2]."""
    lambda_importance: float = 2.0
    """Weight lambda of the relative velocity in the interaction direction [s]."""
    gamma: float = 0.35
    """Interaction range scale: B = gamma |D| [m]."""
    n: float = 2.0
    """Angular decay of the sideways (deflecting) term."""
    n_prime: float = 3.0
    """Angular decay of the braking term."""
    obstacle_factor: float = 10.0
    """Obstacle repulsion strength A_W [m/s^2]."""
    obstacle_sigma: float = 0.2
    """Obstacle repulsion range sigma [m]."""
    neighbor_dist: float = 5.0
    """Agents and obstacles farther than this (gap) are ignored [m]."""
    dt: float = 0.1
    """Time step [s]."""

    def __post_init__(self) -> None:
        for name in ("tau", "gamma", "obstacle_sigma", "neighbor_dist", "dt"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ConfigError(
                    f"SocialForceParams.{name} must be a positive number, got {value}"
                )
        for name in ("ped_factor", "lambda_importance", "n", "n_prime", "obstacle_factor"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise ConfigError(f"SocialForceParams.{name} must be >= 0, got {value}")


@njit(cache=True)
def pair_force(dx, dy, gap, rvx, rvy, coefs):
    """Moussaid repulsion on i from j [m/s^2].

    :param dx, dy: unit vector e_ij from i to j.
    :param gap: distance between the two bodies [m] (clamped at 0 by the caller).
    :param rvx, rvy: relative velocity v_i - v_j [m/s].
    :param coefs: :class:`SocialForceCoefs` (it reads ``a_ped``, ``lam``, ``gamma``,
        ``n_ang`` and ``n_prime``).
    :return: (fx, fy).
    """
    a, lam, gamma, n, n_prime = coefs.a_ped, coefs.lam, coefs.gamma, coefs.n_ang, coefs.n_prime
    qx = lam * rvx + dx
    qy = lam * rvy + dy
    q = math.sqrt(qx * qx + qy * qy)
    if q < 1e-9:
        return 0.0, 0.0
    tx = qx / q
    ty = qy / q
    b = gamma * q
    theta = math.atan2(tx * dy - ty * dx, tx * dx + ty * dy)  # from t to e
    base = math.exp(-gap / b)
    f_v = base * math.exp(-((n_prime * b * theta) ** 2))
    sgn = 1.0 if theta > 0.0 else (-1.0 if theta < 0.0 else 0.0)
    f_a = sgn * base * math.exp(-((n * b * theta) ** 2))
    # n_ij = left normal of t = (-ty, tx)
    return -a * (f_v * tx - f_a * ty), -a * (f_v * ty + f_a * tx)


@njit(cache=True)
def _closest_on_segment(px, py, ax, ay, bx, by):
    ex = bx - ax
    ey = by - ay
    ll = ex * ex + ey * ey
    s = ((px - ax) * ex + (py - ay) * ey) / ll
    s = min(max(s, 0.0), 1.0)
    return ax + s * ex, ay + s * ey


@njit(cache=True)
def _guard(vx, vy, ex, ey, gap, share, dt):
    """Limit the closing speed along unit e to share * gap / dt."""
    allowed = share * gap / dt
    c = vx * ex + vy * ey
    if c > allowed:
        vx -= (c - allowed) * ex
        vy -= (c - allowed) * ey
    return vx, vy


class SocialAgents(NamedTuple):
    """The pedestrians of :func:`_social_force_kernel` (:class:`~drlth.sim.crowd.orca.CrowdInputs`'
    arrays), read only: E environments, M pedestrians."""

    pos: np.ndarray  #: float32 [E, M, 2] [m]
    vel: np.ndarray  #: float32 [E, M, 2] old velocities [m/s]
    pref: np.ndarray  #: float32 [E, M, 2] preferred velocities [m/s]
    radius: np.ndarray  #: float32 [E, M] [m]
    max_speed: np.ndarray  #: float32 [E, M] [m/s]
    active: np.ndarray  #: bool [E, M]
    ignore_robot: np.ndarray  #: bool [E, M] the pedestrian does not see external agent 0


class ExternalAgents(NamedTuple):
    """The non-cooperating agents of :func:`_social_force_kernel` (index 0: the robot),
    read only: E environments, Mx agents."""

    pos: np.ndarray  #: float32 [E, Mx, 2] [m]
    vel: np.ndarray  #: float32 [E, Mx, 2] [m/s]
    radius: np.ndarray  #: float32 [E, Mx] [m]
    active: np.ndarray  #: bool [E, Mx]


class SocialPolygons(NamedTuple):
    """The obstacle polygons of :func:`_social_force_kernel`: the
    :class:`~drlth.sim.crowd.obstacles.ObstacleSet` arrays it reads (V vertices per env),
    read only."""

    point: np.ndarray  #: float32 [E, V, 2] vertex position [m]
    next: np.ndarray  #: int32 [E, V] the edge's end vertex
    polygon: np.ndarray  #: int32 [E, V] polygon id of the vertex
    closed: np.ndarray  #: bool [E, V] the polygon has an interior
    count: np.ndarray  #: int32 [E] vertices per env


class SocialForceCoefs(NamedTuple):
    """:class:`SocialForceParams` as the kernel takes them (all float64)."""

    tau: float  #: relaxation time [s]
    a_ped: float  #: pedestrian repulsion A [m/s^2]
    lam: float  #: lambda [s]
    gamma: float  #: B = gamma |D|
    n_ang: float  #: angular decay n
    n_prime: float  #: angular decay n'
    a_obs: float  #: obstacle repulsion A_W [m/s^2]
    sigma: float  #: obstacle range sigma [m]
    cutoff: float  #: neighbour gap cut-off [m]
    dt: float  #: time step [s]

    @classmethod
    def of(cls, p: SocialForceParams) -> SocialForceCoefs:
        """The coefficients of ``p``, as float64."""
        return cls(
            float(p.tau), float(p.ped_factor), float(p.lambda_importance), float(p.gamma),
            float(p.n), float(p.n_prime), float(p.obstacle_factor), float(p.obstacle_sigma),
            float(p.neighbor_dist), float(p.dt),
        )  # fmt: skip


@njit(cache=True)
def _social_force_kernel(peds, ext, polys, coefs, out):
    """New social-force velocities of every pedestrian into ``out`` (float32 [E, M, 2]):
    ``peds`` :class:`SocialAgents`, ``ext`` :class:`ExternalAgents`, ``polys``
    :class:`SocialPolygons`, ``coefs`` :class:`SocialForceCoefs`."""
    pos, vel, pref, radius, max_speed, active, ignore_robot = peds
    ext_pos, ext_vel, ext_radius, ext_active = ext
    o_pt, o_next, o_polygon, o_closed, o_count = polys
    tau, a_ped, lam, gamma, n_ang, n_prime, a_obs, sigma, cutoff, dt = coefs
    n_env, n_agent = pos.shape[0], pos.shape[1]
    n_ext = ext_pos.shape[1]
    n_vert = o_pt.shape[1]
    best_d = np.empty(n_vert + 1)  # per polygon: squared distance to the nearest point
    best_x = np.empty(n_vert + 1)
    best_y = np.empty(n_vert + 1)
    best_in = np.empty(n_vert + 1, np.bool_)
    decay = math.exp(-dt / tau)
    for e in range(n_env):
        n_poly = 0
        for k in range(o_count[e]):
            n_poly = max(n_poly, o_polygon[e, k] + 1)
        for i in range(n_agent):
            if not active[e, i]:
                out[e, i, 0] = 0.0
                out[e, i, 1] = 0.0
                continue
            px = float(pos[e, i, 0])
            py = float(pos[e, i, 1])
            vx = float(vel[e, i, 0])
            vy = float(vel[e, i, 1])
            r = float(radius[e, i])
            fx = 0.0
            fy = 0.0
            # Pedestrians and external agents.
            for k in range(n_agent + n_ext):
                if k < n_agent:
                    if k == i or not active[e, k]:
                        continue
                    ox, oy = float(pos[e, k, 0]), float(pos[e, k, 1])
                    ovx, ovy = float(vel[e, k, 0]), float(vel[e, k, 1])
                    o_r = float(radius[e, k])
                else:
                    x = k - n_agent
                    if not ext_active[e, x] or (x == 0 and ignore_robot[e, i]):
                        continue
                    ox, oy = float(ext_pos[e, x, 0]), float(ext_pos[e, x, 1])
                    ovx, ovy = float(ext_vel[e, x, 0]), float(ext_vel[e, x, 1])
                    o_r = float(ext_radius[e, x])
                dx = ox - px
                dy = oy - py
                dist = math.sqrt(dx * dx + dy * dy)
                gap = dist - r - o_r
                if gap > cutoff:
                    continue
                if dist > 0.0:
                    dx /= dist
                    dy /= dist
                else:
                    dx = 1.0 if i < k else -1.0
                    dy = 0.0
                gx, gy = pair_force(dx, dy, max(gap, 0.0), vx - ovx, vy - ovy, coefs)
                fx += gx
                fy += gy
            # Obstacles: nearest point of each polygon.
            for q in range(n_poly):
                best_d[q] = np.inf
            for k in range(o_count[e]):
                k2 = o_next[e, k]
                ax, ay = float(o_pt[e, k, 0]), float(o_pt[e, k, 1])
                bx, by = float(o_pt[e, k2, 0]), float(o_pt[e, k2, 1])
                cx, cy = _closest_on_segment(px, py, ax, ay, bx, by)
                d2 = (px - cx) ** 2 + (py - cy) ** 2
                q = o_polygon[e, k]
                if d2 < best_d[q]:
                    best_d[q] = d2
                    best_x[q] = cx
                    best_y[q] = cy
                    # Inside a closed (counter-clockwise) polygon: left of its nearest edge.
                    best_in[q] = o_closed[e, k] and (
                        (bx - ax) * (py - ay) - (by - ay) * (px - ax) > 0.0
                    )
            for q in range(n_poly):
                if best_d[q] == np.inf:
                    continue
                dist = math.sqrt(best_d[q])
                gap = -r if best_in[q] else dist - r
                if gap > cutoff or dist == 0.0:
                    continue
                ux = (px - best_x[q]) / dist  # away from the obstacle
                uy = (py - best_y[q]) / dist
                if best_in[q]:
                    ux, uy = -ux, -uy
                mag = a_obs * math.exp(-max(gap, 0.0) / sigma)
                fx += mag * ux
                fy += mag * uy
            # Exact relaxation + Euler for the rest, then the speed limit.
            p0x = float(pref[e, i, 0])
            p0y = float(pref[e, i, 1])
            nvx = p0x + (vx - p0x) * decay + fx * dt
            nvy = p0y + (vy - p0y) * decay + fy * dt
            vmax = float(max_speed[e, i])
            sp = math.sqrt(nvx * nvx + nvy * nvy)
            if sp > vmax:
                nvx *= vmax / sp
                nvy *= vmax / sp
            # Non-penetration guard, a few passes so that later neighbours do not undo earlier ones.
            for _pass in range(_GUARD_PASSES):
                for k in range(n_agent + n_ext):
                    if k < n_agent:
                        if k == i or not active[e, k]:
                            continue
                        ox, oy, o_r, share = pos[e, k, 0], pos[e, k, 1], radius[e, k], 0.5
                    else:
                        x = k - n_agent
                        if not ext_active[e, x] or (x == 0 and ignore_robot[e, i]):
                            continue
                        ox, oy, o_r, share = (
                            ext_pos[e, x, 0],
                            ext_pos[e, x, 1],
                            ext_radius[e, x],
                            1.0,
                        )
                    dx = float(ox) - px
                    dy = float(oy) - py
                    dist = math.sqrt(dx * dx + dy * dy)
                    if dist > 0.0:
                        dx /= dist
                        dy /= dist
                    else:
                        dx = 1.0 if i < k else -1.0
                        dy = 0.0
                    gap = dist - r - float(o_r)
                    if gap < (nvx * nvx + nvy * nvy) ** 0.5 * dt + 1.0:
                        nvx, nvy = _guard(nvx, nvy, dx, dy, gap, share, dt)
                for q in range(n_poly):
                    if best_d[q] == np.inf or best_d[q] == 0.0:
                        continue
                    dist = math.sqrt(best_d[q])
                    dx = (best_x[q] - px) / dist  # towards the obstacle
                    dy = (best_y[q] - py) / dist
                    if best_in[q]:
                        continue  # inside: the force already pushes out; no approach limit
                    nvx, nvy = _guard(nvx, nvy, dx, dy, dist - r, 1.0, dt)
            out[e, i, 0] = nvx
            out[e, i, 1] = nvy


def social_force_velocities(
    pos: np.ndarray,
    vel: np.ndarray,
    pref_vel: np.ndarray,
    radius: np.ndarray,
    max_speed: np.ndarray,
    active: np.ndarray,
    params: SocialForceParams,
    *,
    obstacles: ObstacleSet | None = None,
    ext_pos: np.ndarray | None = None,
    ext_vel: np.ndarray | None = None,
    ext_radius: np.ndarray | None = None,
    ext_active: np.ndarray | None = None,
    ped_ignore_robot: np.ndarray | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """New social-force velocities of every pedestrian of E environments.

    Same arguments and layouts as :func:`drlth.sim.crowd.orca.orca_velocities`
    (pos/vel/pref_vel [E, M, 2], radius/max_speed/active [E, M], ext_* [E, Mx, ...]).

    :return: float32 [E, M, 2] new velocities [m/s]; inactive slots get 0.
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
    o = obstacles
    _social_force_kernel(
        SocialAgents(pos, vel, pref_vel, radius, max_speed, active, ped_ignore_robot),
        ExternalAgents(ext_pos, ext_vel, ext_radius, ext_active),
        SocialPolygons(o.point, o.next, o.polygon, o.closed, o.count),
        SocialForceCoefs.of(params),
        out,
    )
    if result is not None and result is not out:
        result[...] = out
        return result
    return out
